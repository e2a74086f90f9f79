"""The paper's published gains in this simulator: ``python -m baselines.paper_gains [--dt 0.02]``.

Runs the 13 published values on the S-shape (``controller="paper_gains"``; mu,
not printed in the paper, as 0 and as 0.0625) and prints, from the recorded
trace, the table the README quotes: the MSE triple, the start-up peaks, when the
position error |(e_x, e_y)| first falls below 1 mm after its start-up peak,
whether it then stays below 1 mm until the first arc begins, its value just
before that arc, and the wheel torques.
"""

from __future__ import annotations

import argparse

import numpy as np

from tuners.harness.cli import HelpFormatter
from wmr_gym import PAPER_HYBRID_PARAMS, make_objective

__all__ = ["MUS", "startup_metrics", "paper_gains_table", "main"]

#: The values of the unpublished mu the table shows.
MUS = (0.0, 0.0625)
TOLERANCE = 1e-3  # m


def startup_metrics(t: np.ndarray, position_error: np.ndarray, arc_entry: float, tol: float = TOLERANCE) -> dict:
    """From a position-error trace: its start-up peak, when it first falls below ``tol`` after that peak,
    from when it stays below ``tol`` up to ``arc_entry`` (None: it does not), and its value just before."""
    before = t < arc_entry
    peak = int(np.argmax(np.where(before, position_error, -np.inf)))
    after = np.flatnonzero(before & (t > t[peak]) & (position_error < tol))
    first_below = float(t[after[0]]) if after.size else None
    above = np.flatnonzero(before & (t > t[peak]) & (position_error >= tol))
    last = int(np.flatnonzero(before)[-1])
    stays = (
        None
        if (above.size and above[-1] == last) or first_below is None
        else float(t[above[-1] + 1] if above.size else first_below)
    )
    return {
        "peak": float(position_error[peak]),
        "peak_time": float(t[peak]),
        "first_below": first_below,
        "stays_below_from": stays,
        "before_arc": float(position_error[last]),
        "before_arc_time": float(t[last]),
    }


def paper_gains_table(dt: float = 0.02) -> list[tuple[str, list[str]]]:
    """(quantity, [value for each mu of :data:`MUS`]) rows."""
    objective = make_objective("s_shape", controller="paper_gains", sim={"dt": dt})
    arc_entry = float(objective.problem.task.segment_starts[1])
    columns = []
    for mu in MUS:
        params = PAPER_HYBRID_PARAMS.copy()
        params[4] = mu
        res = objective.evaluate(params[None], record=True)
        tr = res.traces
        err = tr.errors[0]
        m = startup_metrics(tr.t, np.hypot(err[:, 0], err[:, 1]), arc_entry)
        stays = f"from {m['stays_below_from']:.2f} s" if m["stays_below_from"] is not None else "no"
        torque = np.abs(tr.torques[0])
        start = np.abs(err[tr.t < arc_entry, :2]).max(axis=0) * 1e3
        columns.append(
            [
                "[" + ", ".join(f"{v:.3g}" for v in res.mse[0]) + "]",
                f"{start[0]:.1f} mm, {start[1]:.3f} mm",
                f"{np.abs(err[:, 2]).max():.3f} rad",
                f"{m['first_below']:.2f} s" if m["first_below"] is not None else "never",
                stays,
                f"{1e3 * m['before_arc']:.3f} mm at {m['before_arc_time']:.2f} s",
                f"{res.peak_torque[0]:.1f} N m, median |tau| {np.median(torque):.2f} N m",
            ]
        )
    labels = [
        "MSE [e_x, e_y, e_theta]",
        "max |e_x|, |e_y| before the first arc",
        "max |e_theta| over the run",
        "position error first below 1 mm (after its start-up peak)",
        f"stays below 1 mm until the first arc ({arc_entry:.2f} s)",
        "position error just before the first arc",
        "peak wheel torque",
    ]
    return [(label, [c[i] for c in columns]) for i, label in enumerate(labels)]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m baselines.paper_gains", description=__doc__.splitlines()[0], formatter_class=HelpFormatter
    )
    p.add_argument("--dt", type=float, default=0.02, help="control period, s")
    args = p.parse_args(argv)
    if not 0 < args.dt <= 0.5:
        p.error(f"--dt must be in (0, 0.5] s, got {args.dt}")
    print("| quantity | " + " | ".join(f"mu = {mu:g}" for mu in MUS) + " |")
    print("|---|" + "---|" * len(MUS))
    for label, values in paper_gains_table(args.dt):
        cells = [label, *values]
        print("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
