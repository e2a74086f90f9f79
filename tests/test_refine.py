"""``wmrtrack refine``: the ask/tell loop across invocations, its state file, its methods, and the stand-in robots."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from tuners.experiments.refine import ask, best, context_of, init, job_of, status, tell
from tuners.experiments.refine_methods import METHODS, Trial, propose, trust_radius
from wmr_gym import controller_spec, make_problem
from wmr_gym.controllers.delay import ActuationDelay
from wmr_gym.runtime.gains_file import gains_document

ROOT = Path(__file__).resolve().parents[1]
GAINS = ROOT / "examples" / "output" / "lqr_fopid" / "gains.yaml"


@pytest.fixture
def state(tmp_path):
    path = tmp_path / "state.json"
    init(GAINS, path, budget=3)
    return path


def test_ask_and_tell_with_measured_costs_to_the_budget_then_best(state, tmp_path):
    costs = [2e-4, 1e-4, 3e-4]
    for k, c in enumerate(costs, start=1):
        trial = ask(state, tmp_path / "trial.yaml")
        assert trial["id"] == k
        doc = yaml.safe_load((tmp_path / "trial.yaml").read_text())
        assert doc["format"] == "wmrtrack-gains/2" and doc["trial"]["id"] == k  # a gains file the tracker loads
        tell(state, tmp_path / "trial.yaml", cost=c)
    with pytest.raises(ValueError, match="budget of 3 trials is spent.*refine best"):
        ask(state, tmp_path / "trial.yaml")
    top = best(state, tmp_path / "best.yaml")
    assert top["id"] == 2 and yaml.safe_load((tmp_path / "best.yaml").read_text())["trial"]["id"] == 2
    assert any("best: trial 2" in line for line in status(state))


def test_the_first_proposal_is_the_simulations_gains(state, tmp_path):
    trial = ask(state, tmp_path / "trial.yaml")
    doc = yaml.safe_load(GAINS.read_text())
    assert trial["x"] == list(doc["parameters"].values())


def test_tell_refuses_a_trial_never_asked_or_told_twice(state, tmp_path):
    ask(state, tmp_path / "trial.yaml")
    forged = yaml.safe_load((tmp_path / "trial.yaml").read_text())
    forged["trial"]["id"] = 7
    (tmp_path / "forged.yaml").write_text(yaml.safe_dump(forged))
    with pytest.raises(ValueError, match="trial 7 was never asked"):
        tell(state, tmp_path / "forged.yaml", cost=1.0)
    edited = yaml.safe_load((tmp_path / "trial.yaml").read_text())
    edited["parameters"]["kp"] *= 2
    (tmp_path / "edited.yaml").write_text(yaml.safe_dump(edited))
    with pytest.raises(ValueError, match="not trial 1's"):
        tell(state, tmp_path / "edited.yaml", cost=1.0)
    tell(state, tmp_path / "trial.yaml", cost=1.0)
    with pytest.raises(ValueError, match="told already"):
        tell(state, tmp_path / "trial.yaml", cost=1.0)
    ask(state, tmp_path / "t2.yaml")
    with pytest.raises(ValueError, match="finite number >= 0"):
        tell(state, tmp_path / "t2.yaml", cost=float("nan"))


def test_an_unasked_ask_returns_the_pending_trial_again(state, tmp_path):
    first = ask(state, tmp_path / "a.yaml")
    again = ask(state, tmp_path / "b.yaml")
    assert first["id"] == again["id"] and (tmp_path / "a.yaml").read_text() == (tmp_path / "b.yaml").read_text()


@pytest.mark.parametrize("content", ["{not json", json.dumps({"format": "wmrtrack-refine/0", "trials": []})])
def test_a_corrupt_state_or_one_of_another_version_is_refused_and_not_rewritten(tmp_path, content):
    path = tmp_path / "state.json"
    path.write_text(content)
    with pytest.raises(ValueError, match="not rewritten|this version"):
        ask(path, tmp_path / "trial.yaml")
    assert path.read_text() == content and not (tmp_path / "trial.yaml").exists()


def test_init_refuses_to_overwrite_a_state(state):
    with pytest.raises(ValueError, match="exists"):
        init(GAINS, state)


def _recorded_trial(tmp_path, trial_file: Path, shift: float = 0.0) -> Path:
    """The trial's gains run on the simulator, written as a rosbag2 (shifted ``shift`` m in x to break it)."""
    pytest.importorskip("rosbags")
    from wmr_gym.ros.bag import write_run
    from wmr_gym.runtime.gains_file import problem_of, read_gains

    gains = read_gains(trial_file)
    tr = problem_of(gains).evaluate(gains.params[None], record=True).traces
    tr.pose[0, :, 0] += shift
    return write_run(tmp_path / f"run{shift}", tr)


def test_tell_scores_a_recorded_run_and_refuses_another_path(state, tmp_path):
    ask(state, tmp_path / "trial.yaml")
    with pytest.raises(ValueError, match="another path"):
        tell(state, tmp_path / "trial.yaml", _recorded_trial(tmp_path, tmp_path / "trial.yaml", shift=5.0))
    told = tell(state, tmp_path / "trial.yaml", _recorded_trial(tmp_path, tmp_path / "trial.yaml"))
    from wmr_gym.runtime.gains_file import problem_of, read_gains

    trial = read_gains(tmp_path / "trial.yaml")
    expected = problem_of(trial).evaluate(trial.params[None]).cost[0]  # the file's own cost weights
    assert told["cost"] == pytest.approx(expected, rel=1e-9) and not told["unsafe"]
    assert len(json.loads(state.read_text())["trials"][0]["poses"]) > 100  # kept for re-identification


def test_an_ask_killed_midway_leaves_the_state_as_it_was(state, tmp_path):
    ask(state, tmp_path / "trial.yaml")
    tell(state, tmp_path / "trial.yaml", cost=1e-4)
    before = state.read_bytes()
    cmd = [sys.executable, "-m", "tuners.commands", "refine", "ask", str(state), "--out", str(tmp_path / "t2.yaml")]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    time.sleep(1.5)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert state.read_bytes() == before
    assert sorted(p.name for p in state.parent.iterdir() if p.name.startswith(state.name)) == [state.name]
    assert ask(state, tmp_path / "t2.yaml")["id"] == 2  # and the loop goes on


def test_the_command_line_runs_a_step_and_says_what_to_do_next(tmp_path):
    run = [sys.executable, "-m", "tuners.commands", "refine"]
    s = str(tmp_path / "s.json")
    assert subprocess.run([*run, "init", str(GAINS), "--state", s, "--budget", "2"], check=True).returncode == 0
    out = subprocess.run([*run, "ask", s, "--out", str(tmp_path / "t.yaml")], capture_output=True, text=True)
    assert out.returncode == 0 and "wmrtrack refine tell" in out.stdout
    bad = subprocess.run([*run, "tell", s, str(tmp_path / "t.yaml")], capture_output=True, text=True)
    assert bad.returncode == 2 and "a RUN or --cost" in bad.stderr


# --- the methods ------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def ctx():
    job = job_of(GAINS)
    return context_of(job, np.array(list(yaml.safe_load(GAINS.read_text())["parameters"].values())), candidates=64)


@pytest.mark.parametrize("method", METHODS)
def test_every_method_proposes_gains_in_the_box_the_same_for_the_same_trials(ctx, method):
    trials = [Trial(ctx.x_sim, 3e-7), Trial(ctx.x_sim * 1.01, 4e-7)]
    if method == "reident":
        one = np.array([[1.0, 1.0, 1.0]])
        trials = [Trial(t.x, t.cost, poses=ctx.simulate(t.x[None], one, 0)[0, 0]) for t in trials]
    a, b = propose(method, ctx, trials, 0), propose(method, ctx, trials, 0)
    assert a.tolist() == b.tolist()
    assert np.all(a >= ctx.bounds[:, 0]) and np.all(a <= ctx.bounds[:, 1])


def test_the_simulation_informed_proposals_pass_the_verdict(ctx):
    trials = [Trial(ctx.x_sim, 3e-7)]
    for _ in range(3):
        x = propose("sim_residual", ctx, trials, 1)
        assert ctx.safe(x[None])[0]
        trials.append(Trial(x, float(ctx.sim_cost(x[None])[0]) * 1.3))


def test_the_trust_region_doubles_on_a_new_best_and_halves_on_a_failure_or_an_unsafe_trial():
    x = np.zeros(3)
    assert trust_radius([Trial(x, 1.0)]) == 0.05
    assert trust_radius([Trial(x, 1.0), Trial(x, 0.5)]) == 0.1
    assert trust_radius([Trial(x, 1.0), Trial(x, 2.0)]) == 0.025
    assert trust_radius([Trial(x, 1.0), Trial(x, 0.1, unsafe=True)]) == 0.025


def test_an_actuation_delay_applies_each_input_one_period_late():
    problem = make_problem(controller="bsc_fopid", task="circle")
    x = np.asarray(controller_spec("bsc_fopid").default)[None]
    plain, late = problem.build(x), ActuationDelay(problem.build(x), 1)
    for c in (plain, late):
        c.reset(dt=0.02, horizon=1.0, pose=np.zeros((1, 3)), x=np.zeros((1, 4)))
    ref, prev = np.array([0.1, 0.0, 0.2, 0.3, 0.1]), np.zeros((1, 4))
    for k in range(5):
        pose, state = np.array([[0.01 * k, 0.0, 0.0]]), np.array([[0.1, 0.0, 1.0, 1.0]])
        u, v = plain.step(ref, pose, state), late.step(ref, pose, state)
        assert np.array_equal(v, prev)
        prev = u
    with pytest.raises(ValueError, match="whole number"):
        ActuationDelay(plain, -1)
    delayed = problem.run(ActuationDelay(problem.build(x), 1)).cost[0]
    assert delayed != problem.evaluate(x).cost[0]


def test_gains_documents_of_trials_load_as_trackers(tmp_path):
    from wmr_gym import load_tracker

    problem = make_problem(controller="lqr_fopid", task="circle")
    doc = gains_document(problem, np.asarray(problem.controller.default))
    doc["trial"] = {"id": 1}
    (tmp_path / "t.yaml").write_text(yaml.safe_dump(doc))
    assert load_tracker(tmp_path / "t.yaml").dt == problem.sim.dt


@pytest.mark.slow
def test_the_bench_runs_a_small_grid_and_writes_its_table_and_figure(tmp_path):
    out = tmp_path / "bench"
    cmd = [sys.executable, "-m", "tuners.refine_bench", "--robots", "1", "--seeds", "1", "--trials", "5",
           "--reference", "20", "--methods", "sim,sim_residual", "--out", str(out), "--jobs", "1"]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    report = (out / "report.md").read_text()
    assert "| sim_residual |" in report and "gap closed at 5" in report and (out / "refine.png").stat().st_size > 0
    again = subprocess.run([*cmd, "--resume"], capture_output=True, text=True, timeout=600)
    assert again.returncode == 0 and "3 cells (3 already stored)" in again.stderr + again.stdout
