"""What runs on the robot: the tuned controller one control period at a time, and the gains file it reads.

* :func:`load_tracker` / :class:`Tracker` (:mod:`wmr_gym.runtime.tracker`): measured pose and speeds in, wheel
  torques out, numpy only;
* :mod:`wmr_gym.runtime.gains_file`: ``gains.yaml`` (``wmrtrack-gains/2``), written by ``wmrtrack tune``,
  read here.

The simulator imports nothing of this package; its oracle test drives it against the simulator.
"""

from wmr_gym.runtime.gains_file import GAINS_FORMAT, gains_document, read_gains
from wmr_gym.runtime.tracker import Tracker, load_tracker

__all__ = ["GAINS_FORMAT", "Tracker", "gains_document", "load_tracker", "read_gains"]
