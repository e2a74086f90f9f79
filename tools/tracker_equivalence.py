"""The runtime tracker against the simulator: the worst difference of poses and torques, controller x plant.

    python tools/tracker_equivalence.py

For each controller a robot can run, on the physical plant and on MuJoCo, with motors that saturate
(0.3 N m) and without a limit, the controller's default gains are written to a gains file, loaded with
``wmr_gym.load_tracker`` and driven one period at a time against the simulator's own plant. The simulator
records the same closed loop (``record=True``) on the numpy loop and on the compiled one (MuJoCo has only
the numpy loop). Prints a markdown table of the largest absolute difference of the poses (m, rad) and of
the torques (N m) over the whole path, and the fraction of the time a motor sits at its limit.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from test_runtime_tracker import RUNTIME_CONTROLLERS, SATURATING, _drive, _kwargs, _problem, _write  # noqa: E402

from wmr_gym import load_tracker, make_problem  # noqa: E402
from wmr_gym.runtime.verdict import saturation  # noqa: E402


def worst(controller: str, plant: str, limit: float | None, folder: Path) -> dict[str, float]:
    problem = _problem(controller, plant=plant, torque_limit=limit)
    params = np.asarray(problem.controller.default, dtype=float)
    poses, torques = _drive(load_tracker(_write(folder, problem, params)), problem)
    out = {}
    for backend in ("numpy", "compiled"):
        if plant == "mujoco" and backend == "compiled":
            continue  # MuJoCo's plant has no compiled form: the numpy loop is the simulator's one loop there
        run = make_problem(**{**_kwargs(problem), "backend": backend}).evaluate(params[None], record=True)
        tr = run.traces
        out[backend] = max(np.abs(poses - tr.pose[0]).max(), np.abs(torques - tr.torques[0]).max())
        out["at limit"] = float(saturation(run, limit)[0])
    return out


def main() -> None:
    print("| controller | plant | motors | at the limit | vs numpy loop | vs compiled loop |")
    print("|---|---|---|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for controller in RUNTIME_CONTROLLERS:
            for plant in ("physical", "mujoco"):
                for limit in (SATURATING, None):
                    w = worst(controller, plant, limit, Path(tmp))
                    cells = [f"{w[b]:.1e}" if b in w else "-" for b in ("numpy", "compiled")]
                    motors = f"{limit:g} N m" if limit else "unlimited"
                    held = f"{w['at limit']:.0%}"
                    print(f"| {controller} | {plant} | {motors} | {held} | {cells[0]} | {cells[1]} |")


if __name__ == "__main__":
    main()
