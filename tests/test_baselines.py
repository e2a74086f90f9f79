import numpy as np
import pytest

from baselines import available_baselines, make_baseline, reproduce
from tuners.harness.store import read_rows
from wmr_gym import make_objective
from wmr_gym.tasks.trajectories import PAPER_TASKS as TASKS


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("name", available_baselines())
def test_each_baseline_tracks_each_task_on_its_default_gains(name, task):
    b = make_baseline(name)
    res = make_objective(task, controller=name).evaluate(np.array([b.default]), record=True)
    assert not res.diverged[0]
    err = res.traces.errors[0]
    assert np.hypot(err[:, 0], err[:, 1]).max() < 0.05  # metres
    assert np.isfinite(res.cost[0]) and res.cost[0] < 5e-3


@pytest.mark.parametrize("name", [n for n in available_baselines() if make_baseline(n).tunable])
def test_absurd_gains_diverge_cleanly(name):
    b = make_baseline(name)
    absurd = -50.0 * np.abs(np.array(b.default)) - 50.0
    absurd[[i for i, p in enumerate(b.param_names) if p.startswith(("q", "r_", "lambda", "mu"))]] = 0.5
    obj = make_objective("circle", controller=name, sim={"dt": 0.05})
    res = obj.evaluate(absurd[None])
    assert res.diverged[0]
    assert np.isfinite(res.cost[0]) and res.cost[0] > obj.problem.sim.worst_tracking_cost
    assert np.all(np.isfinite(res.peak_torque))


def test_unknown_baseline_lists_the_valid_ones():
    with pytest.raises(ValueError, match="available baselines: .*kanayama_lqr"):
        make_baseline("lyapunov")


def test_paper_gains_baseline_runs_the_13_published_values_exactly():
    from wmr_gym import PAPER_HYBRID_PARAMS, HybridController, make_task, simulate

    b = make_baseline("paper_gains")
    assert not b.tunable
    ours = make_objective("s_shape", controller="paper_gains").evaluate(np.array([b.default]))
    direct = simulate(HybridController(PAPER_HYBRID_PARAMS[None]), make_task("s_shape"))
    assert ours.cost[0] == direct.cost[0]


def test_the_ablation_fixes_the_orders():
    p = np.array(make_baseline("pid_lqr").default)
    ablation = make_objective("circle", controller="pid_lqr")(p[None])
    full = make_objective("circle")(np.r_[p[:3], 0.0, 0.0, p[3:]][None])
    assert ablation[0] == full[0]


EXPECTED = [
    "report.md",
    "all_tasks.csv",
    "s_shape_vs_paper.csv",
    "circle_vs_11.csv",
    "figure8_table3.csv",
    "fig4_path.png",
    "fig5_errors.png",
    "fig6_velocities.png",
    "fig7_torques.png",
    "fig8_circle_paths.png",
    "fig9_circle_errors.png",
    "fig10_figure8_paths.png",
    "tuning.sqlite",
    "compute.md",
]


@pytest.mark.slow
def test_quick_reproduction_writes_every_table_and_figure(tmp_path):
    assert reproduce.main(["--quick", "--out", str(tmp_path), "--jobs", "1", "--no-progress"]) == 0
    for name in EXPECTED:
        assert (tmp_path / name).stat().st_size > 0, name
    report = (tmp_path / "report.md").read_text()
    for heading in ("All baselines on all tasks", "S-shape", "Circle", "Table 3", "claims hold"):
        assert heading in report
    tunable = [n for n in available_baselines() if make_baseline(n).tunable]
    try:
        import casadi  # noqa: F401

        nmpc = 3  # the NMPC tuned on each task, beside the baselines
    except ImportError:
        nmpc = 0
    assert len(read_rows(tmp_path / "tuning.sqlite")) == 3 * len(tunable) + nmpc
    if nmpc:
        assert "| NMPC, default weights | s_shape | 1 |" in report and "| NMPC, weights tuned by cma |" in report
    compute = (tmp_path / "compute.md").read_text()
    assert "| lqr_fopid | numpy law |" in compute and ("| nmpc | CasADi solve |" in compute) == bool(nmpc)


def test_interrupted_reproduction_resumes_without_duplicates(tmp_path, monkeypatch):
    real = reproduce.run_tune_cell
    calls = {"n": 0}

    def flaky(cell, progress=None):
        calls["n"] += 1
        if calls["n"] == 4:
            raise KeyboardInterrupt
        return real(cell, progress)

    args = ["--quick", "--out", str(tmp_path), "--jobs", "1", "--no-progress", "--baselines", "lqr_fopid,kanayama_lqr",
            "--no-nmpc"]  # fmt: skip
    monkeypatch.setattr(reproduce.EXPERIMENT, "runner", staticmethod(flaky))  # the driver calls its runner
    assert reproduce.main(args) == 130
    assert len(read_rows(tmp_path / "tuning.sqlite")) == 3
    monkeypatch.setattr(reproduce.EXPERIMENT, "runner", staticmethod(real))
    assert reproduce.main(args) == 2  # refuses to mix without --resume
    assert reproduce.main([*args, "--resume"]) == 0
    rows = read_rows(tmp_path / "tuning.sqlite")
    assert len(rows) == 6 and len({r.key for r in rows}) == 6
    assert (tmp_path / "report.md").exists()


def test_reproduce_rejects_unknown_names(capsys):
    for argv in (["--baselines", "nope"], ["--tuner", "nope"], ["--nmpc-budget", "0"]):
        with pytest.raises(SystemExit) as exc:
            reproduce.main(argv)
        assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "available" in err and "--nmpc-budget must be >= 1" in err


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--quick", "--budget", "0"], "--budget and --population must be >= 1"),
        (["--quick", "--population", "0"], "--budget and --population must be >= 1"),
        (["--quick", "--dt", "0"], "--dt must be in"),
        (["--dt", "-1"], "--dt must be in"),
        (["--jobs", "0"], "--jobs must be"),
    ],
)
def test_reproduce_refuses_values_it_used_to_replace_by_defaults(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        reproduce.main(argv)
    assert exc.value.code == 2 and message in capsys.readouterr().err


def test_startup_metrics_tell_a_dip_below_the_tolerance_from_settling():
    from baselines.paper_gains import startup_metrics

    t = np.arange(0, 4, 0.5)
    dip = np.array([0.0, 5e-3, 2e-3, 5e-4, 8e-4, 1.2e-3, 1.1e-3, 9e-4])  # below 1 mm at 1.5 s, back above at 2.5 s
    m = startup_metrics(t, dip, arc_entry=3.2)
    assert (m["peak_time"], m["first_below"], m["stays_below_from"]) == (0.5, 1.5, None)
    assert m["before_arc"] == 1.1e-3 and m["before_arc_time"] == 3.0
    settles = np.array([0.0, 5e-3, 2e-3, 1.2e-3, 8e-4, 7e-4, 5e-4, 1e-4])
    m = startup_metrics(t, settles, arc_entry=3.2)
    assert m["first_below"] == 2.0 and m["stays_below_from"] == 2.0
    assert startup_metrics(t, np.full(8, 5e-3), arc_entry=3.2)["first_below"] is None


def test_paper_gains_table_prints_the_trace_figures(capsys):
    from baselines import paper_gains

    assert paper_gains.main(["--dt", "0.05"]) == 0
    out = capsys.readouterr().out
    assert "first below 1 mm" in out and "mu = 0.0625" in out and out.count("\n") == 9


def test_a_failed_reproduction_cell_is_named_and_the_rest_reported(tmp_path, capsys, monkeypatch):
    """Through the one driver: a cell that raises leaves its baseline out of the report; the rest is reported."""
    from baselines import reproduce

    real = reproduce.run_tune_cell

    def failing(cell, progress=None):
        if cell.baseline == "kanayama_lqr":
            raise RuntimeError("this cell fails on purpose")
        return real(cell, progress)

    monkeypatch.setattr(reproduce.EXPERIMENT, "runner", staticmethod(failing))
    argv = ["--quick", "--no-nmpc", "--out", str(tmp_path), "--jobs", "1", "--no-progress"]
    assert reproduce.main([*argv, "--baselines", "lqr_fopid,kanayama_lqr"]) == 1
    printed = capsys.readouterr()
    assert "left out of the report (a cell failed): kanayama_lqr" in printed.out
    report = (tmp_path / "report.md").read_text()
    assert "Reproduction of Hussein" in report and "Kanayama" not in report.split("## Which")[0]
