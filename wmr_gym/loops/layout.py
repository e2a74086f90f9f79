"""The layout both loops share: the per-run accumulator row and the trace columns (docs/design.md#the-simulator).

The compiled kernel writes these offsets (numba reads module constants as compile-time constants) and
the Python side reads them back; the numpy loop builds the same traces from :data:`RECORD_FIELDS`.
"""

from __future__ import annotations

__all__ = [
    "ACC_SQ",
    "ACC_EFFORT",
    "ACC_PEAK_U",
    "ACC_PEAK_X",
    "ACC_ALIVE",
    "ACC_T_DIV",
    "ACC_WIDTH",
    "RECORD_FIELDS",
    "REC_WIDTH",
    "REC_POSE",
    "REC_ERRORS",
    "REC_STATE",
    "REC_COMMAND",
    "REC_INPUTS",
    "REF_WIDTH",
]

#: A reference sample [X_d, Y_d, theta_d, v_d, omega_d]: the first columns of a kinematic law's ``aux`` row
#: (a fractional memory's tail row may follow: :attr:`wmr_gym.controllers.base.LawKernel.tail_memory`).
REF_WIDTH = 5

#: The accumulator row of a run: squared errors (x, y, theta), effort, peak |u| (4), peak |v|, |omega|,
#: alive (1.0 or 0.0), divergence time.
ACC_SQ = 0
ACC_EFFORT = 3
ACC_PEAK_U = 4
ACC_PEAK_X = 8
ACC_ALIVE = 10
ACC_T_DIV = 11
ACC_WIDTH = 12

#: The compiled loop's per-run integers: the run's task (its row of the reference table), its own samples, and
#: the samples to simulate (all of them when recording, so every trace has the batch's length).
INT_TASK, INT_RUN_STEPS, INT_LOOP, INT_WIDTH = 0, 1, 2, 3
#: The compiled loop's per-run reals: the duration, the start pose (3), the start state (4), and the runaway
#: rule's bounds on |V| and |omega| (2).
REAL_DURATION, REAL_POSE0, REAL_X0, REAL_RUNAWAY, REAL_WIDTH = 0, 1, 4, 8, 10
#: The compiled loop's scalars: dt, the inputs' bound, the squared position-error bound, and two switches (1.0
#: or 0.0): the plant is the paper's, the law pair is the paper's (each then called directly, not through a
#: function pointer, which numba cannot inline).
SCAL_DT, SCAL_MAX_CONTROL, SCAL_BOUND2, SCAL_PAPER_PLANT, SCAL_PAPER_LAWS, SCAL_WIDTH = 0, 1, 2, 3, 4, 5

#: Trace columns of a recorded run, in order, with their widths.
RECORD_FIELDS: tuple[tuple[str, int], ...] = (("pose", 3), ("errors", 3), ("state", 4), ("command", 2), ("inputs", 4))
REC_WIDTH = sum(w for _, w in RECORD_FIELDS)
REC_POSE, REC_ERRORS, REC_STATE, REC_COMMAND, REC_INPUTS = 0, 3, 6, 10, 12
