"""Draw a run from its rosbag2 alone: the odometry's path against the reference path, and the position error.

    python tools/plot_bag.py BAG --out FIGURE.png [--title TEXT]

It reads ``/odom`` and ``/reference_pose`` with ``rosbags`` (through :mod:`wmr_gym.ros.bag`), nothing from the
simulator, so what it draws is what a robot's own bag would show in Foxglove or PlotJuggler.
"""

from __future__ import annotations

import argparse

import numpy as np


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("bag")
    p.add_argument("--out", required=True)
    p.add_argument("--title", default=None)
    args = p.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from wmr_gym.ros.bag import read_odometry, read_reference

    t, odom = read_odometry(args.bag)
    tr, ref = read_reference(args.bag)
    err = np.hypot(*(np.interp(tr, t, odom[:, 0]) - ref[:, 0], np.interp(tr, t, odom[:, 1]) - ref[:, 1]))
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.5))
    a.plot(ref[:, 0], ref[:, 1], "k--", lw=1.2, label="/reference_pose")
    a.plot(odom[:, 0], odom[:, 1], lw=1.5, label="/odom")
    a.set_aspect("equal", adjustable="datalim")
    a.set(xlabel="x (m)", ylabel="y (m)")
    a.legend()
    b.plot(tr, 100 * err)
    b.set(xlabel="t (s)", ylabel="position error (cm)")
    fig.suptitle(args.title or f"{args.bag}, read back with rosbags")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"{args.out}: {len(t)} odometry messages, RMS position error {100 * np.sqrt(np.mean(err**2)):.3f} cm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
