"""``import wmr_gym`` loads none of the heavy libraries that only some of its functions need."""

from __future__ import annotations

import json
import subprocess
import sys

#: Loaded on first use only: python-control (the LQR oracle), matplotlib (figures), torch (RL, BO), MuJoCo,
#: CasADi (the NMPC), pydantic (problem files), scipy.interpolate (paths through points), rosbags (bags).
LAZY = ("control", "matplotlib", "torch", "mujoco", "casadi", "pydantic", "scipy.interpolate", "rosbags")


def test_import_wmr_gym_loads_no_heavy_library():
    code = f"import sys, json, wmr_gym; print(json.dumps([m for m in {list(LAZY)!r} if m in sys.modules]))"
    loaded = json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
    assert loaded == []


def test_the_lazy_root_names_resolve_and_are_listed():
    import wmr_gym

    assert {"load_job", "load_problem", "TuningJob"} <= set(wmr_gym.__all__)
    assert callable(wmr_gym.load_job) and wmr_gym.TuningJob.__name__ == "TuningJob"
