"""``wmrtrack tune`` a robot owner can trust: one run a folder, whole files, Ctrl-C kept, files from elsewhere refused.

The fault tests run the real command in child processes and stop them with real signals (SIGINT, SIGKILL), on real
files, a real lock and a real file-size limit (``RLIMIT_FSIZE``, as ``ulimit -f`` sets it).
"""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from tuners.experiments.tune import main
from tuners.harness.outdir import FolderBusy, OutputFolder
from wmr_gym import load_job

ROOT = Path(__file__).resolve().parents[1]
PATH_CSV = (ROOT / "examples" / "path.csv").read_text()


def _job(tmp_path: Path, **changes) -> Path:
    """A cheap problem file in ``tmp_path``: the example robot on a short path, one robot an evaluation."""
    doc = {
        "robot": {"mass": 12.0, "body_inertia": 0.4, "wheel_radius": 0.08, "track": 0.4, "wheel_inertia": 0.002},
        "motors": {"max_torque": 5.0},
        "path": {"waypoints": [[0, 0], [0.6, 0], [1.0, 0.4]], "speed": 0.3},
        "robust": {"scenarios": 0},
        "verdict": {"perturbed": 2, "mujoco": False},
        "budget": 60,
    }
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(doc.get(key), dict):
            doc[key] = {**doc[key], **value}
        else:
            doc[key] = value
    f = tmp_path / "job.yaml"
    f.write_text(yaml.safe_dump(doc))
    return f


def _default_sigint() -> None:
    """A child that takes Ctrl-C, as a terminal's does, even when the suite runs where SIGINT is ignored (a
    background job of a non-interactive shell ignores it, and its children inherit that)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _tune(*args: str, cwd: Path, preexec_fn=None, **kwargs) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "tuners.tune", *args, "--no-progress"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}

    def setup() -> None:
        _default_sigint()
        if preexec_fn is not None:
            preexec_fn()

    return subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=setup, **kwargs)  # fmt: skip


def _files(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (the run's bags are folders), by its path relative to it."""
    return {str(q.relative_to(folder)): q.read_bytes() for q in sorted(folder.rglob("*")) if q.is_file()}


def _finish(p: subprocess.Popen, timeout: float = 600) -> tuple[int, str, str]:
    out, err = p.communicate(timeout=timeout)
    return p.returncode, out, err


def _wait_for(path: Path, p: subprocess.Popen, timeout: float = 300) -> None:
    t0 = time.monotonic()
    while not path.exists():
        assert p.poll() is None, f"the run ended before {path.name} appeared: {p.communicate()}"
        assert time.monotonic() - t0 < timeout, f"{path} did not appear"
        time.sleep(0.02)


def _gains(out: Path) -> dict:
    return yaml.safe_load((out / "gains.yaml").read_text())


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


# --- one run a folder ----------------------------------------------------------------------------------------------


def test_a_second_run_into_a_full_folder_is_refused_and_force_replaces_it_whole(tmp_path, capsys):
    f = _job(tmp_path)
    out = tmp_path / "out"
    assert main([str(f), "--out", str(out), "--no-progress"]) == 0
    first = (out / "gains.yaml").read_bytes()
    capsys.readouterr()
    assert main([str(f), "--out", str(out), "--no-progress", "--seed", "1"]) == 2
    err = capsys.readouterr().err
    assert "--force" in err and len(err.strip().splitlines()) == 1
    assert (out / "gains.yaml").read_bytes() == first  # untouched
    (out / "old_node.ros2.yaml").write_text("a file of an earlier run\n")
    assert main([str(f), "--out", str(out), "--no-progress", "--seed", "1", "--force"]) == 0
    assert not (out / "old_node.ros2.yaml").exists() and _gains(out)["tuner"]["seed"] == 1
    assert _leftovers(tmp_path) == []  # no lock, staging or checkpoint left beside it


def test_convergence_csv_holds_plain_numbers(tmp_path):
    f = _job(tmp_path)
    assert main([str(f), "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    lines = (tmp_path / "o" / "convergence.csv").read_text().splitlines()
    assert lines[0] == "episodes,best_cost" and len(lines) > 1
    for line in lines[1:]:
        e, c = line.split(",")
        assert int(e) >= 1 and np.isfinite(float(c))


def test_a_folder_in_use_by_another_process_is_refused(tmp_path, capsys):
    out = tmp_path / "busy"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from tuners.harness.outdir import OutputFolder\n"
            f"with OutputFolder({str(out)!r}):\n    print('held', flush=True); time.sleep(60)",
        ],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(FolderBusy, match="in use by another run"):
            OutputFolder(out).__enter__()
        assert main([str(_job(tmp_path)), "--out", str(out), "--no-progress"]) == 2
        assert "in use by another run" in capsys.readouterr().err
    finally:
        holder.kill()
        holder.wait()
    with OutputFolder(out) as folder:  # the holder's death released its lock
        assert folder.staging.is_dir()
    assert _leftovers(tmp_path) == []


def _first_run(tmp_path: Path) -> tuple[Path, Path, dict[str, bytes]]:
    """A finished run in ``tmp_path/out``: the problem file, the folder, and its files' bytes."""
    f = _job(tmp_path)
    out = tmp_path / "out"
    assert _finish(_tune(str(f), "--out", str(out), cwd=tmp_path))[0] == 0
    return f, out, _files(out)


@pytest.mark.slow
def test_sigkill_at_any_moment_leaves_the_earlier_run_or_the_new_one_never_a_mix(tmp_path):
    f, out, before = _first_run(tmp_path)
    outcomes = set()
    for delay in (0.0, 0.05, 0.15, 0.3, 0.6):
        p = _tune(str(f), "--out", str(out), "--force", "--seed", "3", cwd=tmp_path)
        line = p.stdout.readline()
        while line and not line.startswith("tuned in"):
            line = p.stdout.readline()
        time.sleep(delay)  # killed while judging, writing or renaming, by the delay
        p.send_signal(signal.SIGKILL)
        p.wait()
        now = _files(out)
        if now == before:
            outcomes.add("old")
        else:
            gains = yaml.safe_load(now["gains.yaml"])
            assert gains["tuner"]["seed"] == 3 and b", seed 3," in now["report.md"] and "convergence.png" in now
            outcomes.add("new")
            before = now
    assert outcomes  # each kill left one whole run; the next run clears what the kill left beside the folder
    assert _finish(_tune(str(f), "--out", str(out), "--force", cwd=tmp_path))[0] == 0
    assert _leftovers(tmp_path) == []


@pytest.mark.slow
def test_a_full_disk_keeps_the_earlier_run_whole(tmp_path):
    f, out, before = _first_run(tmp_path)

    def small_disk():  # as `ulimit -f 16`: no file may grow past 16 KB (the figures are larger)
        resource.setrlimit(resource.RLIMIT_FSIZE, (16 * 1024, 16 * 1024))

    code, _, err = _finish(
        _tune(str(f), "--out", str(out), "--force", "--seed", "2", cwd=tmp_path, preexec_fn=small_disk)
    )
    assert code == 1 and "the folder is as it was" in err and "Traceback" not in err
    assert _files(out) == before
    assert _leftovers(tmp_path) == []


# --- Ctrl-C, SIGKILL and --resume --------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGKILL], ids=["sigint", "sigkill"])
def test_a_stopped_run_resumes_to_the_uninterrupted_result_counting_each_evaluation_once(tmp_path, stop):
    # the noisy twin: the resumed run must also draw the noise the uninterrupted run drew
    f = _job(tmp_path, budget=400, noise={"pose_sd": 1e-3, "velocity_sd": 5e-3, "redraw": True})
    code, _, err = _finish(_tune(str(f), "--out", str(tmp_path / "whole"), cwd=tmp_path))
    assert code == 0, err
    out = tmp_path / "out"
    p = _tune(str(f), "--out", str(out), "--checkpoint-every", "0", cwd=tmp_path)
    checkpoint = tmp_path / ".out.partial" / "checkpoint.json"
    _wait_for(checkpoint, p)
    p.send_signal(stop)
    code, _, err = _finish(p)
    if stop == signal.SIGINT:
        assert code == 130 and len(err.strip().splitlines()) == 1 and "--resume" in err and "Traceback" not in err
    else:
        assert code == -signal.SIGKILL
    saved = json.loads(checkpoint.read_text())
    assert 0 < saved["evaluations"] < 400 and saved["best_so_far"]["cost"] > 0
    assert not out.exists()  # nothing half-done in the folder
    code, _, err = _finish(_tune(str(f), "--out", str(out), "--resume", cwd=tmp_path))
    assert code == 0, err
    whole, resumed = _gains(tmp_path / "whole"), _gains(out)
    assert resumed["tuner"]["evaluations"] == whole["tuner"]["evaluations"] == 400
    assert resumed["parameters"] == whole["parameters"] and resumed["result"] == whole["result"]
    assert (out / "convergence.csv").read_text() == (tmp_path / "whole" / "convergence.csv").read_text()
    assert not checkpoint.parent.exists()


def test_resume_refuses_a_missing_torn_or_foreign_checkpoint(tmp_path, capsys):
    f = _job(tmp_path)
    out = tmp_path / "out"
    assert main([str(f), "--out", str(out), "--resume", "--no-progress"]) == 2
    assert "no checkpoint" in capsys.readouterr().err
    partial = tmp_path / ".out.partial"
    partial.mkdir()
    (partial / "checkpoint.json").write_text('{"format": "wmrtrack-tune-checkpoint/1", "job": ')
    assert main([str(f), "--out", str(out), "--resume", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "torn" in err and "checkpoint.json" in err
    (partial / "checkpoint.json").write_text(json.dumps({"format": "wmrtrack-tune-checkpoint/1", "job": {}}))
    assert main([str(f), "--out", str(out), "--resume", "--no-progress"]) == 2
    assert "another problem" in capsys.readouterr().err


# --- files from elsewhere, and strict values ----------------------------------------------------------------------


def _problem(tmp_path: Path, csv: str, text: str = PATH_CSV) -> Path:
    (tmp_path / "p.csv").write_text(text)
    doc = {"robot": {"mass": 12.0, "body_inertia": 0.4, "wheel_radius": 0.08, "track": 0.4}}
    doc["path"] = {"csv": csv, "speed": 0.4}
    f = tmp_path / "job.yaml"
    f.write_text(yaml.safe_dump(doc))
    return f


def test_a_path_file_outside_the_problems_folder_is_refused_and_never_echoed(tmp_path):
    secret = tmp_path / "secret.csv"
    secret.write_text("root:*:19000:0:99999:7:::\n")
    inner = tmp_path / "job"
    inner.mkdir()
    (inner / "link.csv").symlink_to(secret)
    for name in (str(secret), "../secret.csv", "link.csv"):
        with pytest.raises(ValueError, match="leads outside the problem file's folder") as err:
            load_job(_problem(inner, name))
        assert "root:" not in str(err.value) and "--allow-outside-paths" in str(err.value)
    with pytest.raises(ValueError, match="expected a header") as err:  # allowed, read, and still not echoed
        load_job(_problem(inner, "../secret.csv"), allow_outside_paths=True)
    assert "root:" not in str(err.value)
    (tmp_path / "good.csv").write_text(PATH_CSV)
    assert load_job(_problem(inner, "../good.csv"), allow_outside_paths=True).path_sha256


def test_devices_fifos_large_files_and_symlink_loops_are_refused_before_they_are_read(tmp_path):
    os.mkfifo(tmp_path / "fifo.csv")
    (tmp_path / "loop.csv").symlink_to(tmp_path / "loop.csv")
    with open(tmp_path / "big.csv", "wb") as fh:
        fh.truncate(65 * 2**20)  # a sparse file: 65 MiB to stat, nothing to read
    (tmp_path / "zero.csv").symlink_to("/dev/zero")
    cases = {
        "fifo.csv": "not a regular file",
        "loop.csv": "symlink loop",
        "big.csv": "more than the 64 MiB",
        "zero.csv": "not a regular file",
    }
    for name, message in cases.items():
        with pytest.raises(ValueError, match=message):
            load_job(_problem(tmp_path, name), allow_outside_paths=True)
    os.mkfifo(tmp_path / "job_fifo.yaml")
    with pytest.raises(ValueError, match="problem file is a device, FIFO or socket"):
        load_job(tmp_path / "job_fifo.yaml")


def test_a_bad_line_is_quoted_short(tmp_path):
    with pytest.raises(ValueError, match=r"p.csv:3: not a number: '2,") as err:
        load_job(_problem(tmp_path, "p.csv", "x,y\n0,0\n2," + "9" * 500 + "x\n"))
    assert len(str(err.value)) < 300


BAD_VALUES = [
    (
        "duplicate key",
        "robot:\n  mass: 1\n  mass: 2\n",
        r"job.yaml:3: not valid YAML \(duplicate key 'mass' \(first at line 2\)",
    ),
    ("boolean torque", {"motors": {"max_torque": True}}, r"motors.max_torque: expected a number, got true"),
    ("boolean mass", {"robot": {"mass": False}}, r"robot.mass: expected a number, got false"),
    ("huge budget", {"budget": 10**23}, r"budget: Input should be less than or equal to 1000000"),
    ("float budget", {"budget": 30.5}, r"budget: expected a whole number, got 30.5"),
    ("long integer", "budget: " + "9" * 5000 + "\n", r"job.yaml:1: not valid YAML \(an integer of 5000 characters"),
    ("tiny dt", {"dt": 1e-300}, r"dt: Input should be greater than or equal to 0.0001"),
    ("tiny speed", {"path": {"speed": 1e-300}}, r"path.speed: Input should be greater than or equal to 0.001"),
    ("long node", {"node": "n" * 300}, r"node: 'nnnn.*' is not a ROS 2 node name"),
    ("digit node", {"node": "9lives"}, r"node: '9lives' is not a ROS 2 node name"),
    ("nan start", {"path": {"start": [float("nan"), 0.0, 0.0]}}, r"path.start.0: Input should be a finite number"),
    ("short start", {"path": {"start": [0.0, 0.0]}}, r"path: .*start must be \[x, y, theta\]"),
    ("not utf-8", b"robot:\n  mass: \xff\n", r"job.yaml:2: the problem file is not UTF-8 text"),
    ("long path", {"path": {"waypoints": [[0, 0], [3e5, 0]]}}, r"too long to sample|lasts .* more than"),
    ("too many points", {"path": {"waypoints": [[i, 0] for i in range(100_001)]}}, r"100,001 points, more than"),
]


@pytest.mark.parametrize(("label", "change", "message"), BAD_VALUES, ids=[b[0] for b in BAD_VALUES])
def test_bad_values_get_one_line_naming_the_file_and_the_key(tmp_path, label, change, message):
    f = tmp_path / "job.yaml"
    base = {"robot": {"mass": 12.0, "body_inertia": 0.4, "wheel_radius": 0.08, "track": 0.4}}
    base["path"] = {"waypoints": [[0, 0], [1, 0], [1, 1]], "speed": 0.3}
    if isinstance(change, dict):
        for key, value in change.items():
            base[key] = {**base[key], **value} if isinstance(value, dict) and key in base else value
        f.write_text(yaml.safe_dump(base))
    elif isinstance(change, bytes):
        f.write_bytes(change)
    else:
        f.write_text(change)
    with pytest.raises(ValueError, match=message) as err:
        load_job(f)
    assert "\n" not in str(err.value) and str(err.value).startswith(str(f)) and "initial_offset" not in str(err.value)


def test_a_byte_order_mark_is_accepted_in_the_problem_and_the_path_file(tmp_path):
    f = _problem(tmp_path, "p.csv", "\ufeff" + PATH_CSV)
    f.write_text("\ufeff" + f.read_text(), encoding="utf-8")
    job = load_job(f)
    assert job.problem.task.duration > 0


# --- honest verdicts -------------------------------------------------------------------------------------------


def test_not_ready_comes_with_measured_remedies_in_the_console_and_the_report(tmp_path, capsys):
    f = _job(tmp_path, verdict={"max_rms_error": 1e-5, "perturbed": 2, "mujoco": False}, budget=30)
    assert main([str(f), "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "NOT READY" in printed and "margins, nominal: RMS" in printed
    assert "a slower path does not pass" in printed or "path.speed" in printed
    for other in ("bsc_fopid", "stanley", "pid_lqr", "rpp"):
        assert f"controller: {other}, tuned for 20 evaluations, is" in printed
    report = (tmp_path / "o" / "report.md").read_text()
    assert "## Remedies" in report and "controller: stanley, tuned for 20 evaluations" in report
    assert "cost (nominal robot)" in report and "tuned cost: the nominal robot" in report


def test_controller_auto_tunes_the_candidates_and_says_which_it_kept_and_why(tmp_path, capsys):
    f = _job(tmp_path, controller="auto", budget=50)
    assert main([str(f), "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "controller: auto (bsc_fopid, lqr_fopid, stanley, pid_lqr, rpp)" in printed
    chosen = printed.split("auto: chosen: ")[1].split(" ")[0]
    assert _gains(tmp_path / "o")["controller"] == chosen
    assert printed.count("margin") >= 5 and "## Choice" in (tmp_path / "o" / "report.md").read_text()
    assert main([str(f), "--out", str(tmp_path / "o2"), "--resume", "--no-progress"]) == 2


def test_the_verdict_checks_the_simulated_wheel_speeds_against_the_motors(tmp_path):
    from wmr_gym.runtime.verdict import judge, saturation, wheel_speed

    eq22 = {"lqr_model": "eq22"}  # the design whose loop overshoots the path's wheel speeds (a test of the verdict)
    job = load_job(_job(tmp_path, **eq22))
    ref = job.problem.task.reference(np.linspace(0, job.problem.task.duration, 2001))
    need = float(((np.abs(ref[:, 3]) + 0.2 * np.abs(ref[:, 4])) / 0.08).max())  # what the path itself asks
    box = np.asarray(job.problem.bounds)
    points = np.random.default_rng(0).uniform(box[:, 0], box[:, 1], (200, box.shape[0]))
    runs = job.problem.evaluate(points, record=True)
    peaks = wheel_speed(runs)
    calm = saturation(runs, 5.0) <= 0.05  # within every other bar: the wheel speed is the one that binds
    fast = np.flatnonzero(~runs.diverged & calm & (peaks > 1.1 * need))
    assert fast.size, "no gains of the sample drive a wheel past the path's own need"
    x, peak = points[fast[0]], float(peaks[fast[0]])
    loose_rms = {"max_rms_error": 0.5, "perturbed": 2, "mujoco": False}  # the wheel speed is the bar that binds
    motors = {"max_torque": 5.0, "max_speed": 0.5 * (need + peak)}
    tight = load_job(_job(tmp_path, motors=motors, verdict=loose_rms, **eq22))
    verdict = judge(tight, x, mujoco=False)  # the path passes the file's check; the simulated wheels do not
    assert not verdict.checks[0].ok and "wheel speed" in verdict.checks[0].line()
    assert verdict.checks[0].margin < 0
    motors = {"max_torque": 5.0, "max_speed": 1.01 * peak}
    loose = judge(load_job(_job(tmp_path, motors=motors, verdict=loose_rms, **eq22)), x)
    assert loose.checks[0].ok and loose.checks[0].worst_wheel_speed == pytest.approx(peak)
    assert 0 < loose.checks[0].margin < 0.02


def test_a_missing_mujoco_extra_is_named_not_dropped(tmp_path):
    script = (
        "import sys, builtins\n"
        "real = builtins.__import__\n"
        "def block(name, *a, **k):\n"
        "    if name == 'mujoco' or name.startswith('mujoco.'):\n"
        "        raise ImportError('mujoco blocked for this test')\n"
        "    return real(name, *a, **k)\n"
        "builtins.__import__ = block\n"
        "import numpy as np\n"
        "from wmr_gym import load_job\n"
        "from wmr_gym.runtime.verdict import judge\n"
        f"job = load_job({str(_job(tmp_path, verdict={'perturbed': 1, 'mujoco': True}))!r})\n"
        "print('\\n'.join(judge(job, np.asarray(job.problem.controller.default)).lines()))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "mujoco     SKIPPED (install the mujoco extra" in run.stdout


def test_gains_on_a_bound_are_named_and_the_search_key_moves_the_box(tmp_path):
    from tuners.experiments.tune_remedies import bound_warnings

    job = load_job(_job(tmp_path, search={"kp": [0.2, 3.0], "q1": [1.0, 50.0]}))
    names = list(job.problem.controller.param_names)
    box = np.asarray(job.problem.bounds)
    assert box[names.index("kp")].tolist() == [0.2, 3.0] and box[names.index("q1")].tolist() == [1.0, 50.0]
    x = box.mean(axis=1)
    x[names.index("kp")] = 2.99
    lines = bound_warnings(job, x)
    assert len(lines) == 1 and "kp = 2.99 sits on its upper bound 3" in lines[0] and "search:" in lines[0]
    with pytest.raises(ValueError, match=r"search.kpp: not a parameter of lqr_fopid; did you mean 'kp'\?"):
        load_job(_job(tmp_path, search={"kpp": [0.1, 1.0]}))
    with pytest.raises(ValueError, match=r"search.kp: give \[low, high\] with low < high"):
        load_job(_job(tmp_path, search={"kp": [2.0, 1.0]}))


# --- paths as robot people write them ---------------------------------------------------------------------------

LAWN = [[0, 0], [0.8, 0], [0.8, 0.2], [0, 0.2], [0, 0.4], [0.8, 0.4], [0.8, 0.6], [0, 0.6]]


def test_corner_waypoints_get_round_corners_that_stay_in_the_field(tmp_path):
    spline = load_job(_job(tmp_path, path={"waypoints": LAWN, "speed": 0.3}))
    assert spline.stray_m > 0.3 and any("strays up to" in w and "corner_radius" in w for w in spline.warnings)
    rounded = load_job(_job(tmp_path, path={"waypoints": LAWN, "speed": 0.15, "corner_radius": "auto"}))
    task = rounded.problem.task
    xy = task.reference(np.linspace(0, task.duration, 20001))[:, :2]
    assert xy.min(axis=0).tolist() >= [-1e-3, -1e-3] and xy.max(axis=0).tolist() <= [0.801, 0.601]
    assert rounded.stray_m < 0.05 and not any("strays" in w for w in rounded.warnings)
    with pytest.raises(ValueError, match="corner_radius: rounds the corners of x,y points"):
        load_job(_job(tmp_path, path={"waypoints": [[0, 0, 0], [1, 0, 5], [1, 1, 9]], "corner_radius": 0.1}))


@pytest.mark.parametrize(
    ("label", "path", "robot", "message"),
    [
        ("millimetres", {"waypoints": [[0, 0], [3000, 0], [3000, 2000]], "speed": 0.4}, {}, "are its units metres"),
        ("never cruises", {"waypoints": [[0, 0], [0.5, 0], [1, 0.3]], "speed": 10.0}, {}, "too short to reach 10 m/s"),
        ("t column", {"waypoints": [[0, 0, 2], [1, 0, 6], [1, 1, 10]], "speed": 0.4}, {}, "speed: not used"),
        ("t offset", {"waypoints": [[0, 0, 2], [1, 0, 6], [1, 1, 10]]}, {}, "t column starts at 2 s"),
        ("a tonne", {"waypoints": [[0, 0], [1, 0], [1, 1]], "speed": 0.3}, {"mass": 1200.0}, "over a tonne"),
    ],
)
def test_likely_mistakes_in_a_valid_file_get_a_warning_before_tuning(tmp_path, capsys, label, path, robot, message):
    changes = {"path": path, "robot": robot, "motors": {"max_torque": 5000.0}} if robot else {"path": path}
    f = _job(tmp_path, **changes)
    job = load_job(f)
    assert any(message in w for w in job.warnings), job.warnings


@pytest.mark.slow
def test_a_long_tune_says_how_long_it_will_take(tmp_path):
    p = _tune(str(_job(tmp_path, budget=200_000)), "--out", str(tmp_path / "o"), cwd=tmp_path)
    line, t0 = "", time.monotonic()
    while "min left" not in line and time.monotonic() - t0 < 120:
        line = p.stderr.readline()
    p.send_signal(signal.SIGINT)
    _finish(p)
    assert "min left" in line and "evaluations in" in line


def test_a_problem_file_too_large_to_parse_quickly_is_refused_before_it_is_parsed(tmp_path):
    f = tmp_path / "job.yaml"
    with open(f, "wb") as fh:
        fh.write(b"robot: {mass: 1}\n")
        fh.truncate(9 * 2**20)
    t0 = time.monotonic()
    with pytest.raises(ValueError, match="the problem file has 9,437,184 bytes, more than the 8 MiB"):
        load_job(f)
    assert time.monotonic() - t0 < 1.0


def test_a_stated_tolerance_holds(tmp_path):
    with pytest.raises(
        ValueError, match=r"path.tolerance: the reference strays up to 4\d.\d cm .* than the 5 cm stated"
    ):
        load_job(_job(tmp_path, path={"waypoints": LAWN, "speed": 0.3, "tolerance": 0.05}))
    job = load_job(_job(tmp_path, path={"waypoints": LAWN, "speed": 0.15, "corner_radius": "auto", "tolerance": 0.05}))
    assert job.stray_m < 0.05
