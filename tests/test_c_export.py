"""The C99 export: compiled by the system's gcc with -std=c99 -Wall -Werror, driven through ctypes in the closed loop.

The C controller and the Python tracker are handed the same measurements each period (the plant driven by the
Python tracker's torques) and must command the same torques to 1e-9 N m over the whole path.
"""

from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from test_runtime_tracker import SATURATING, _problem, _write  # noqa: E402

from wmr_gym import load_tracker, plant_step  # noqa: E402
from wmr_gym.runtime.c_export import C_CONTROLLERS, export_c  # noqa: E402

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")

Vec = ctypes.POINTER(ctypes.c_double)


def _compile(folder: Path) -> ctypes.CDLL:
    lib = folder / "libwmr.so"
    cmd = ["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-shared", "-fPIC"]
    subprocess.run([*cmd, "-o", str(lib), str(folder / "wmr_controller.c"), "-lm"], check=True, capture_output=True)
    c = ctypes.CDLL(str(lib))
    c.wmr_controller_size.restype = ctypes.c_size_t
    c.wmr_controller_reset.argtypes = [ctypes.c_void_p, Vec]
    c.wmr_controller_step.argtypes = [ctypes.c_void_p, ctypes.c_double, Vec, Vec, Vec, Vec, Vec]
    return c


def _arr(values) -> ctypes.Array:
    values = [float(v) for v in values]
    return (ctypes.c_double * len(values))(*values)


class CController:
    def __init__(self, lib: ctypes.CDLL) -> None:
        self.lib = lib
        self.mem = ctypes.create_string_buffer(lib.wmr_controller_size())

    def reset(self, pose) -> int:
        return self.lib.wmr_controller_reset(self.mem, _arr(pose))

    def step(self, t, pose, velocity, wheel_speeds, reference) -> tuple[int, np.ndarray]:
        out = _arr([0.0, 0.0])
        code = self.lib.wmr_controller_step(
            self.mem, float(t), _arr(pose), _arr(velocity), _arr(wheel_speeds), _arr(reference), out
        )
        return code, np.array(out[:])


def _lockstep(trk, c: CController, problem, *, poke=None) -> float:
    """Both controllers on the measurements of the loop the Python tracker closes; the worst torque difference."""
    pose = np.asarray(trk.reference(0.0)[:3], dtype=float)[None].copy()
    x = np.zeros((1, 4))
    advance = plant_step(problem.robot, problem.plant, trk.dt).start(pose, x)
    trk.reset(pose=pose[0])
    assert c.reset(pose[0]) == 0
    worst = 0.0
    for k in range(trk.n_steps):
        t = k * trk.dt
        if poke is not None:
            poke(k, t, c, pose[0], x[0], trk.reference(t))
        tau = trk.step(t, pose=pose[0], velocity=x[0, :2], wheel_speeds=x[0, 2:])
        code, tau_c = c.step(t, pose[0], x[0, :2], x[0, 2:], trk.reference(t))
        assert code == 0
        worst = max(worst, float(np.abs(tau - tau_c).max()))
        pose, x = advance(pose, x, np.concatenate([[0.0, 0.0], tau])[None])
    return worst


@pytest.mark.parametrize("controller", ["lqr_fopid", "pid_lqr", "bsc_fopid"])
@pytest.mark.parametrize("saturated", [True, False], ids=["saturating", "unlimited"])
def test_the_c_controller_commands_the_python_trackers_torques(tmp_path, controller, saturated):
    problem = _problem(controller, torque_limit=SATURATING if saturated else None)
    gains = _write(tmp_path, problem, problem.controller.default)
    export_c(gains, tmp_path / "c")
    worst = _lockstep(load_tracker(gains), CController(_compile(tmp_path / "c")), problem)
    assert worst <= 1e-9


def test_a_bad_measurement_is_refused_and_leaves_the_state_as_it_was(tmp_path):
    problem = _problem("lqr_fopid", torque_limit=SATURATING)
    gains = _write(tmp_path, problem, problem.controller.default)
    export_c(gains, tmp_path / "c")
    c = CController(_compile(tmp_path / "c"))

    def poke(k, t, ctl, pose, x, ref):
        if k in (5, 40):  # a NaN pose, an infinite speed, a reference gone bad, and time that goes back
            code, tau = ctl.step(t, pose, [math.inf, 0.0], x[2:], ref)
            assert code == 1 and tau.tolist() == [0.0, 0.0]
            assert ctl.step(t, pose, x[:2], x[2:], [math.nan] * 5)[0] == 1
            assert ctl.step(t - 1.0, pose, x[:2], x[2:], ref)[0] == 1
            assert ctl.step(t, [math.nan, 0.0, 0.0], x[:2], x[2:], ref)[0] == 1

    # the refused calls changed nothing: the torques still follow the Python tracker's to the end
    assert _lockstep(load_tracker(gains), c, problem, poke=poke) <= 1e-9
    assert c.reset([0.0, math.nan, 0.0]) == 1


def test_single_precision_is_an_option_and_its_deviation_is_small(tmp_path):
    problem = _problem("lqr_fopid", torque_limit=SATURATING)
    gains = _write(tmp_path, problem, problem.controller.default)
    export_c(gains, tmp_path / "c", precision="float")
    assert "typedef float real;" in (tmp_path / "c" / "wmr_controller.c").read_text()
    worst = _lockstep(load_tracker(gains), CController(_compile(tmp_path / "c")), problem)
    assert 1e-9 < worst < 1e-3  # float's rounding shows, and stays far below the motors' resolution


def test_a_controller_without_a_c_version_is_refused_naming_those_with_one(tmp_path):
    problem = _problem("stanley")
    gains = _write(tmp_path, problem, problem.controller.default)
    with pytest.raises(ValueError, match=r"'stanley' has no C version; these have one: lqr_fopid, .*bsc_fopid"):
        export_c(gains, tmp_path / "c")
    assert set(C_CONTROLLERS) >= {"lqr_fopid", "bsc_fopid", "pid_lqr"}


def test_the_reference_is_written_as_a_c_array_and_a_csv(tmp_path):
    problem = _problem("bsc_fopid")
    gains = _write(tmp_path, problem, problem.controller.default)
    trk = load_tracker(gains)
    export_c(gains, tmp_path / "h")
    export_c(gains, tmp_path / "csv", reference="csv")
    header = (tmp_path / "h" / "wmr_reference.h").read_text()
    assert f"#define WMR_REFERENCE_ROWS {trk.n_steps}" in header
    table = np.loadtxt(tmp_path / "csv" / "wmr_reference.csv", delimiter=",", skiprows=1)
    assert table.shape == (trk.n_steps, 6)
    np.testing.assert_array_equal(table[7, 1:], trk.reference(7 * trk.dt))
    main = tmp_path / "h" / "main.c"  # the header is valid C that a program includes as it is
    main.write_text('#include "wmr_reference.h"\nint main(void) { return WMR_REFERENCE[1][3] > 0.0 ? 0 : 1; }\n')
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Werror", "-o", str(tmp_path / "m"), str(main)], check=True)
    assert subprocess.run([str(tmp_path / "m")]).returncode == 0


def test_the_command_line_exports_and_refuses_with_exit_2(tmp_path):
    problem = _problem("lqr_fopid")
    gains = _write(tmp_path, problem, problem.controller.default)
    run = subprocess.run(
        [sys.executable, "-m", "tuners.commands", "export", "c", str(gains), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert run.returncode == 0 and (tmp_path / "o" / "wmr_controller.c").exists(), run.stderr
    other = _write(tmp_path, _problem("rpp"), _problem("rpp").controller.default)
    run = subprocess.run(
        [sys.executable, "-m", "tuners.commands", "export", "c", str(other), "--out", str(tmp_path / "p")],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert run.returncode == 2 and "no C version" in run.stderr


def test_the_c_controller_of_the_two_motor_design_commands_the_trackers_torques(tmp_path):
    from wmr_gym import ControllerConfig

    config = ControllerConfig(lqr_model="no_slip", wheel_inertia=0.002, design_period=0.02)
    problem = _problem("lqr_fopid", torque_limit=SATURATING, controller_config=config)
    gains = _write(tmp_path, problem, problem.controller.default)
    export_c(gains, tmp_path / "c")
    assert load_tracker(gains).problem.controller_config == config  # the gains file carries the design
    assert _lockstep(load_tracker(gains), CController(_compile(tmp_path / "c")), problem) <= 1e-9
