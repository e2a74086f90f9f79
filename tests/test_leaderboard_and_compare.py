import json
import sqlite3

import numpy as np
import pytest
from scipy import stats

import wmr_gym
from tuners.analysis.summary import best_so_far, summarise
from tuners.experiments import compare
from tuners.harness.cells import CellSpec, run_cell
from tuners.harness.rows import CPU_SECONDS, LeaderboardRow, LeaderboardStore
from tuners.harness.store import read_rows
from tuners.reporting.summary import to_csv, to_markdown, to_text


def row(tuner, seed, cost, task="t", budget=10, history=None):
    return LeaderboardRow(
        tuner=tuner,
        task=task,
        seed=seed,
        budget=budget,
        best_cost=cost,
        evaluations=budget,
        wall_time=1.0,
        metrics={"mse": [cost, 0.0, 0.0]},
        best_x=[0.0] * 11,
        history=history or [[5, 2 * cost], [10, cost]],
    )


def test_store_appends_whole_lines_and_skips_a_torn_one(tmp_path):
    store = LeaderboardStore(tmp_path / "lb.jsonl")
    store.append(row("igwo", 0, 1.0))
    store.append(row("gwo", 0, 2.0))
    with open(store.path, "a") as fh:
        fh.write('{"tuner": "pso", "task": "t", "se')  # a crash mid-write
    rows = store.rows()
    assert [r.tuner for r in rows] == ["igwo", "gwo"]
    assert all(line.endswith("}") for line in store.path.read_text().splitlines()[:2])


def test_an_append_after_a_torn_tail_starts_a_new_line(tmp_path):
    store = LeaderboardStore(tmp_path / "lb.jsonl")
    store.append(row("igwo", 0, 1.0))
    with open(store.path, "a") as fh:
        fh.write('{"tuner": "pso", "ta')
    store.append(row("gwo", 0, 2.0))
    assert [r.tuner for r in store.rows()] == ["igwo", "gwo"] and store.unreadable_lines() == 1


def test_stores_concatenate(tmp_path):
    a, b = LeaderboardStore(tmp_path / "a.jsonl"), LeaderboardStore(tmp_path / "b.jsonl")
    a.append(row("igwo", 0, 1.0))
    b.append(row("igwo", 1, 3.0))
    (tmp_path / "all.jsonl").write_text(a.path.read_text() + b.path.read_text())
    assert [r.seed for r in LeaderboardStore(tmp_path / "all.jsonl").rows()] == [0, 1]


def test_non_finite_values_round_trip(tmp_path):
    store = LeaderboardStore(tmp_path / "lb.jsonl")
    r = row("igwo", 0, float("inf"))
    store.append(r)
    json.loads(store.path.read_text())  # valid JSON, no bare Infinity
    assert store.rows()[0].best_cost == float("inf")


def test_summary_statistics_ranks_and_test_against_igwo():
    rows = []
    for seed in range(6):
        rows.append(row("igwo", seed, 1.0 + seed * 0.01))
        rows.append(row("gwo", seed, 2.0 + seed * 0.01))
        rows.append(row("pso", seed, 0.5 + seed * 0.001, history=[[2, 0.5 + seed * 0.001]]))
    s = {x.tuner: x for x in summarise(rows)}
    assert s["pso"].mean_rank == 1.0 and s["igwo"].mean_rank == 2.0 and s["gwo"].mean_rank == 3.0
    assert s["igwo"].median == pytest.approx(1.025)
    assert s["gwo"].sd == pytest.approx(np.std([2 + i * 0.01 for i in range(6)], ddof=1))
    # every gwo run is worse than every igwo run: P = 0, and unpaired U gives a small p
    assert s["gwo"].p_improve == 0.0 and s["pso"].p_improve == 1.0
    raw = stats.mannwhitneyu([2 + i * 0.01 for i in range(6)], [1 + i * 0.01 for i in range(6)]).pvalue
    assert s["gwo"].p_mann_whitney == pytest.approx(raw)
    assert s["gwo"].p_holm == pytest.approx(min(1.0, 2 * raw))  # two comparisons, equal p: Holm doubles both
    assert np.isnan(s["igwo"].p_holm) and np.isnan(s["igwo"].p_improve)
    lo, hi = s["gwo"].median_ci_low, s["gwo"].median_ci_high
    assert 2.0 <= lo <= s["gwo"].median <= hi <= 2.05
    # within 5 % of the best cost any tuner found (0.5): only pso, at its 2nd evaluation
    assert s["pso"].evals_to_5pct == 2 and s["pso"].reached_5pct == 6
    assert s["gwo"].evals_to_5pct == float("inf") and s["gwo"].reached_5pct == 0
    text, md, csv = to_text(list(s.values())), to_markdown(list(s.values())), to_csv(list(s.values()))
    assert "pso" in text and md.count("|") > 30 and csv.splitlines()[0].startswith("task,budget,tuner")


def test_summary_of_awkward_stores_prints_what_it_can_and_says_why():
    rows = [row("igwo", 0, 1.0, task="a")]  # one run
    rows += [row("gwo", s, float("inf"), task="a", history=[[10, float("inf")]]) for s in range(5)]  # all diverged
    rows += [row("pso", s, 1.0, task="a") for s in range(5)]  # ties with igwo's run
    rows += [row("cma", s, 0.5 + s, task="b") for s in range(3)]  # on one task only, no igwo there
    s = {(x.task, x.tuner): x for x in summarise(rows)}
    assert np.isnan(s[("a", "igwo")].sd) and np.isnan(s[("a", "igwo")].median_ci_low)
    assert s[("a", "gwo")].median == float("inf") and np.isnan(s[("a", "gwo")].median_ci_low)
    assert s[("a", "gwo")].p_improve == 0.0 and s[("a", "pso")].p_improve == 0.5
    assert np.isnan(s[("a", "pso")].p_holm)  # a single igwo run: no test
    assert np.isnan(s[("b", "cma")].p_improve)
    text, md = to_text(list(s.values())), to_markdown(list(s.values()))
    assert "nan" not in text.lower() and "nan" not in md.lower()
    assert "no igwo runs in this table" in text and "fewer than 4 runs" in text and "infinite cost" in text
    assert " inf " in text


def test_rows_carry_provenance_and_a_table_of_mixed_code_warns(tmp_path):
    from dataclasses import replace

    from tuners.harness.provenance import fingerprint, provenance

    here = provenance()
    assert here["packages"]["numpy"] == np.__version__ and here["python"]
    assert here["backend"] in ("compiled", "numpy") and here["machine"]["cpus"] >= 1
    store = LeaderboardStore(tmp_path / "lb.jsonl")
    store.append(replace(row("igwo", 0, 1.0), provenance=here))
    (tmp_path / "lb.jsonl").open("a").write(
        json.dumps({**json.loads(row("gwo", 0, 2.0).to_json()), "provenance": {}}) + "\n"
    )
    rows = store.rows()
    assert rows[0].provenance == json.loads(json.dumps(here)) and rows[1].provenance == {}
    text = to_text(summarise(rows))
    assert "mixes rows from 2 code versions" in text and fingerprint(here) in text
    assert "mixes" not in to_text(summarise(rows[:1]))


def test_evals_to_5pct_counts_exactly_half_the_runs():
    rows = [row("igwo", s, 1.0, history=[[3, 1.0]]) for s in range(2)]
    rows += [row("gwo", s, 2.0, history=[[4, 2.0]]) for s in range(2)]
    rows += [row("pso", 0, 1.0, history=[[7, 1.0]]), row("pso", 1, 5.0, history=[[7, 5.0]])]
    s = {x.tuner: x for x in summarise(rows)}
    assert s["pso"].reached_5pct == 1 and s["pso"].evals_to_5pct == 7  # 1 of 2: half, reported
    assert s["gwo"].evals_to_5pct == float("inf")


def test_best_so_far_is_a_step_function():
    h = np.array([[10, 5.0], [20, 3.0], [30, 1.0]])
    np.testing.assert_array_equal(best_so_far(h, np.array([5, 10, 25, 40])), [np.nan, 5.0, 3.0, 1.0])


def test_bad_flags_exit_with_2(capsys):
    for argv in (
        ["--tuners", "nope"],
        ["--tasks", "spiral"],
        ["--seeds", "3-1"],
        ["--budget", "zero"],
        ["--jobs", "0"],
        ["--resume", "--fresh"],
        ["--bogus"],
    ):
        with pytest.raises(SystemExit) as exc:
            compare.main(argv)
        assert exc.value.code == 2, argv
    assert "available: " in capsys.readouterr().err


def test_parse_seeds():
    assert compare.parse_seeds("0-3") == [0, 1, 2, 3]
    assert compare.parse_seeds("5,1,1") == [1, 5]


ARGS = ["--tuners", "random,igwo", "--tasks", "circle", "--seeds", "0-1", "--budget", "16", "--population", "8"]
FAST = ["--dt", "0.1", "--no-progress"]


def test_compare_runs_resumes_and_never_duplicates(tmp_path, capsys):
    out = tmp_path / "run"
    assert compare.main([*ARGS, *FAST, "--jobs", "1", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "task circle, budget 16" in printed and "igwo" in printed
    for name in ("leaderboard.sqlite", "summary.md", "summary.csv", "convergence_circle_16.png"):
        assert (out / name).stat().st_size > 0
    assert len(read_rows(out / "leaderboard.sqlite")) == 4
    # without --resume an existing store is refused
    assert compare.main([*ARGS, *FAST, "--out", str(out)]) == 2
    # a missing row (a cell an interrupted run never finished) is redone by --resume, and only it
    with sqlite3.connect(out / "leaderboard.sqlite") as db:
        db.execute("delete from cells where rowid = (select max(rowid) from cells)")
    assert compare.main([*ARGS, *FAST, "--jobs", "1", "--out", str(out), "--resume"]) == 0
    rows = read_rows(out / "leaderboard.sqlite")
    assert len(rows) == 4 and len({r.key for r in rows}) == 4
    assert "1 cells run" in capsys.readouterr().out


def test_interrupt_keeps_finished_rows(tmp_path, monkeypatch):
    out = tmp_path / "run"
    calls = {"n": 0}
    real = compare.Compare.runner

    def flaky(spec, progress=None):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(spec, progress)

    monkeypatch.setattr(compare.Compare, "runner", staticmethod(flaky))  # the experiment's cell runner
    assert compare.main([*ARGS, *FAST, "--jobs", "1", "--out", str(out)]) == 130
    assert len(read_rows(out / "leaderboard.sqlite")) == 2


@pytest.mark.slow
def test_parallel_jobs_give_the_same_rows_as_in_process(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert compare.main([*ARGS, *FAST, "--jobs", "1", "--out", str(a)]) == 0
    assert compare.main([*ARGS, *FAST, "--jobs", "2", "--out", str(b)]) == 0
    ra = {r.key: r for r in read_rows(a / "leaderboard.sqlite")}
    rb = {r.key: r for r in read_rows(b / "leaderboard.sqlite")}
    assert ra.keys() == rb.keys()
    for k in ra:
        assert ra[k].best_cost == rb[k].best_cost and ra[k].history == rb[k].history
        assert ra[k].best_gains == rb[k].best_gains and ra[k].mse == rb[k].mse


def test_a_row_carries_its_cpu_seconds_and_an_older_row_is_priced_at_its_wall_time(tmp_path):
    r = run_cell(CellSpec("random", "circle", 0, 12, {"population": 6}, {"sim": {"dt": 0.1}}))
    assert r.core_seconds == r.extra[CPU_SECONDS] and r.core_seconds > 0
    store = LeaderboardStore(tmp_path / "rows.jsonl")
    store.append(r)
    assert store.rows()[0].core_seconds == r.core_seconds
    older = LeaderboardRow.from_dict({**json.loads(r.to_json()), "extra": {}})  # a row from before cpu_seconds
    assert older.core_seconds == older.wall_time == r.wall_time


def test_a_cell_reports_the_mse_of_its_best_gains():
    r = run_cell(CellSpec("random", "circle", 0, 12, {"population": 6}, {"sim": {"dt": 0.1}}))
    assert r.evaluations == 12 and len(r.mse) == 3 and len(r.best_gains) == 11
    assert r.best_cost == pytest.approx(sum(r.mse))
    assert r.history[-1] == [12.0, r.best_cost]


@pytest.mark.slow
def test_dask_local_cluster_gives_the_same_rows_as_the_local_run(tmp_path):
    pytest.importorskip("distributed")
    a, b = tmp_path / "local", tmp_path / "dask"
    assert compare.main([*ARGS, *FAST, "--jobs", "1", "--out", str(a)]) == 0
    assert compare.main([*ARGS, *FAST, "--jobs", "2", "--scheduler", "local", "--out", str(b)]) == 0
    ra = {r.key: r for r in read_rows(a / "leaderboard.sqlite")}
    rb = {r.key: r for r in read_rows(b / "leaderboard.sqlite")}
    assert ra.keys() == rb.keys() and len(ra) == 4
    for k in ra:
        assert (ra[k].best_cost, ra[k].history, ra[k].best_gains) == (rb[k].best_cost, rb[k].history, rb[k].best_gains)


@pytest.mark.slow
def test_unreachable_scheduler_fails_fast_and_writes_no_row(tmp_path, capsys):
    pytest.importorskip("distributed")
    import time

    t0 = time.perf_counter()
    with pytest.raises(SystemExit) as exc:
        compare.main([*ARGS, *FAST, "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path)])
    assert exc.value.code == 2 and time.perf_counter() - t0 < 30
    assert "cannot reach the Dask scheduler" in capsys.readouterr().err
    assert not (tmp_path / "leaderboard.sqlite").exists()  # refused among the flags, before the store opens


@pytest.mark.slow
def test_contextual_experiment_quick_writes_its_table(tmp_path):
    from tuners.experiments import contextual

    assert contextual.main(["--quick", "--out", str(tmp_path)]) == 0
    text = (tmp_path / "results.md").read_text()
    for method in ("PPO policy, one shot", "IGWO per task, 10 ep", "IGWO on nominal S-shape", "paper's gains"):
        assert method in text
    assert (tmp_path / "amortisation.png").stat().st_size > 0
    lines = (tmp_path / "per_context.csv").read_text().splitlines()
    assert len(lines) == 1 + 5 * 3


def test_robust_experiment_quick_writes_its_table(tmp_path):
    from tuners.experiments import robust

    flags = ["--quick", "--out", str(tmp_path), "--k", "2", "--test-k", "3", "--jobs", "1", "--no-progress"]
    assert robust.main(flags) == 0
    text = (tmp_path / "robust.md").read_text()
    assert "tuned on nominal" in text and "tuned robust" in text and "paper's gains" in text
    rows = (tmp_path / "robust.csv").read_text().splitlines()
    assert len(rows) == 1 + 3


def test_the_robust_experiment_runs_on_the_store_and_resumes(tmp_path, capsys):
    from tuners.experiments import robust
    from tuners.harness.store import read_rows

    flags = ["--quick", "--out", str(tmp_path), "--k", "2", "--test-k", "3", "--seeds", "0-1", "--jobs", "1"]
    assert robust.main([*flags, "--no-progress"]) == 0
    first = (tmp_path / "robust.csv").read_text()
    stored = {r.key: r.to_json() for r in read_rows(tmp_path / robust.STORE_NAME)}
    assert len(stored) == 4  # 2 seeds x (nominal, robust)
    assert robust.main([*flags, "--no-progress"]) == 2  # a store with rows: --resume or --fresh
    capsys.readouterr()
    assert robust.main([*flags, "--no-progress", "--resume"]) == 0
    assert "4 cells (4 already stored)" in capsys.readouterr().out
    assert (tmp_path / "robust.csv").read_text() == first
    assert {r.key: r.to_json() for r in read_rows(tmp_path / robust.STORE_NAME)} == stored


@pytest.mark.parametrize("jobs", ["1", pytest.param("2", marks=pytest.mark.slow)])
def test_a_plugin_registers_a_tuner_without_editing_the_harness(tmp_path, jobs):
    (tmp_path / "my_tuner_plugin.py").write_text(
        "import numpy as np\n"
        "from tuners import Tuner, register_tuner\n"
        "class Centre(Tuner):\n"
        "    name = 'centre'\n"
        "    def _minimize(self, f, bounds):\n"
        "        f(bounds.mean(axis=1)[None, :])\n"
        "register_tuner('centre', Centre, overwrite=True)\n"
    )
    plugin = str(tmp_path / "my_tuner_plugin.py")
    argv = ["--plugin", plugin, "--tuners", "centre", "--tasks", "circle", "--seeds", "0-1", "--budget", "5"]
    out = tmp_path / f"run{jobs}"  # with 2 jobs, the worker processes load the plugin too
    assert compare.main([*argv, *FAST, "--jobs", jobs, "--out", str(out)]) == 0
    rows = read_rows(out / "leaderboard.sqlite")
    assert [r.tuner for r in rows] == ["centre", "centre"] and rows[0].evaluations == 1


def test_unknown_tuner_options_list_the_valid_ones():
    from tuners import make_tuner

    with pytest.raises(ValueError, match="valid options: .*population"):
        make_tuner("igwo", populaton=10)
    with pytest.raises(ValueError, match="population"):
        make_tuner("pso", population=0)
    with pytest.raises(ValueError, match=r"unknown tuner 'bat' \(available: .*igwo"):
        make_tuner("bat")


def test_variants_compare_a_tuner_with_other_options(tmp_path):
    assert compare.parse_variant("igwo2=igwo:shared_draw=false,population=6") == (
        "igwo2",
        "igwo",
        {"shared_draw": False, "population": 6},
    )
    out = tmp_path / "run"
    argv = ["--variant", "igwo2=igwo:shared_draw=false", "--tuners", "igwo,igwo2", "--tasks", "circle"]
    assert compare.main([*argv, "--seeds", "0", "--budget", "16", *FAST, "--jobs", "1", "--out", str(out)]) == 0
    rows = {r.tuner: r for r in read_rows(out / "leaderboard.sqlite")}
    problem = {"problem": {"sim": {"dt": 0.1}}}
    assert rows["igwo2"].options == {"shared_draw": False, "algorithm": "igwo", **problem}
    assert rows["igwo"].options == problem
    for bad in (["--variant", "x"], ["--variant", "v=igwo:nope=1"], ["--variant", "v=bat"]):
        with pytest.raises(SystemExit) as exc:
            compare.main([*bad, "--out", str(tmp_path / "bad")])
        assert exc.value.code == 2


def test_tuner_options_are_checked_in_the_parent_before_any_work(capsys):
    for argv, message in (
        (["--population", "3", "--tuners", "de"], "--tuners de: option 'population' must be an integer >= 5"),
        (["--population", "1", "--tuners", "cma"], "--tuners cma: option 'population'"),
        (["--variant", "igwo=gwo", "--tuners", "igwo"], "is a registered tuner"),
        (["--variant", "a=gwo", "--variant", "a=pso", "--tuners", "a"], "given twice"),
    ):
        with pytest.raises(SystemExit) as exc:
            compare.main(argv)
        assert exc.value.code == 2 and message in capsys.readouterr().err


def test_repeated_names_run_once(tmp_path, capsys):
    argv = ["--tuners", "random,random", "--tasks", "circle,circle", "--seeds", "0", "--budget", "8", "--dt", "0.1"]
    assert compare.main([*argv, "--out", str(tmp_path), "--jobs", "1", "--no-progress"]) == 0
    assert len(read_rows(tmp_path / "leaderboard.sqlite")) == 1
    err = capsys.readouterr().err
    assert "--tuners lists random more than once" in err and "--tasks lists circle more than once" in err


def test_out_and_plugin_problems_exit_2_before_any_work(tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("x")
    bad = tmp_path / "boom.py"
    bad.write_text("raise RuntimeError('boom')\n")
    syntax = tmp_path / "syntax.py"
    syntax.write_text("def f(:\n")
    leaves = tmp_path / "leaves.py"
    leaves.write_text("import sys\nsys.exit(0)\n")
    for argv, message in (
        (["--out", str(afile)], "exists and is not a folder"),
        (["--out", str(afile / "sub")], "is a file, so no folder can be made under it"),
        (["--plugin", str(bad)], "RuntimeError: boom"),
        (["--plugin", str(syntax)], "SyntaxError"),
        (["--plugin", str(leaves)], "SystemExit: 0"),
        (["--out", ""], "--out '': is empty: give a folder (e.g. runs/compare), or '.' for the current one"),
        (["--out", "  "], "is empty"),
    ):
        with pytest.raises(SystemExit) as exc:
            compare.main([*argv, "--tuners", "random", "--seeds", "0", "--budget", "4"])
        assert exc.value.code == 2 and message in capsys.readouterr().err
    assert afile.read_text() == "x"


@pytest.mark.slow
def test_a_resumed_store_with_another_grid_is_summarised_whole_and_fresh_clears_its_figures(tmp_path, capsys):
    out = tmp_path / "run"
    first = ["--tuners", "igwo,random", "--tasks", "circle", "--seeds", "0-1", "--budget", "16", *FAST, "--jobs", "1"]
    assert compare.main([*first, "--out", str(out)]) == 0
    second = [*first[:3], "s_shape", *first[4:]]
    assert compare.main([*second, "--out", str(out), "--resume"]) == 0
    assert "also 1 (task, budget) grid(s) of earlier runs" in capsys.readouterr().out
    summary = (out / "summary.md").read_text()
    assert "### circle, budget 16" in summary and "### s_shape, budget 16" in summary
    assert (out / "convergence_circle_16.png").exists() and (out / "convergence_s_shape_16.png").exists()
    assert compare.main([*second, "--out", str(out), "--fresh"]) == 0
    assert not (out / "convergence_circle_16.png").exists()  # no figure of a discarded grid outlives it
    assert "circle" not in (out / "summary.md").read_text()


@pytest.mark.parametrize(
    "module, argv",
    [
        ("robust", ["--quick", "--budget", "0"]),
        ("robust", ["--quick", "--dt", "0"]),
        ("robust", ["--task", "nope"]),
        ("robust", ["--scenarios", "nope"]),
        ("contextual", ["--quick", "--episodes", "0"]),
        ("contextual", ["--quick", "--tasks", "0"]),
        ("contextual", ["--quick", "--dt", "0"]),
    ],
)
def test_experiments_refuse_values_instead_of_replacing_them_by_defaults(module, argv, capsys):
    import importlib

    with pytest.raises(SystemExit) as exc:
        importlib.import_module(f"tuners.experiments.{module}").parse_args(argv)
    assert exc.value.code == 2 and "error:" in capsys.readouterr().err


def test_x0_flags_are_checked_before_any_work(tmp_path, capsys):
    (tmp_path / "narrow.json").write_text("[[0.5, 0.1]]")
    (tmp_path / "text.json").write_text('{"x0": "paper"}')
    (tmp_path / "many.json").write_text(json.dumps([[0.5] * 11] * 30))
    cases = [
        ("narrow.json", "the gain vector has width 11"),
        ("text.json", "expected a list of gain vectors"),
        ("missing.json", "cannot read it as JSON"),
        ("many.json", "takes at most 20 x0 row(s), got 30"),
    ]
    for name, message in cases:
        with pytest.raises(SystemExit) as exc:
            compare.parse_args(["--x0", str(tmp_path / name), "--tuners", "igwo", "--out", str(tmp_path / "o")])
        assert exc.value.code == 2 and message in capsys.readouterr().err
    args, cells = compare.parse_args(["--x0", "paper", "--tuners", "igwo", "--seeds", "0", "--out", str(tmp_path)])
    assert cells[0].x0 == (tuple(wmr_gym.PAPER_GAINS),) and "x0" in cells[0].recorded_options


def test_a_warm_started_cell_evaluates_the_paper_gains_first(tmp_path):
    args, cells = compare.parse_args(["--x0", "paper", "--tuners", "pso", "--seeds", "0", "--budget", "20", *FAST])
    row = run_cell(cells[0])
    paper_cost = wmr_gym.make_objective("s_shape", sim={"dt": 0.1})(wmr_gym.PAPER_GAINS[None])[0]
    assert row.history[0] == [1.0, paper_cost]  # the first evaluation is the warm start


@pytest.mark.slow
def test_the_contextual_experiment_runs_on_the_store_and_resumes(tmp_path, capsys):
    from tuners.experiments import contextual
    from tuners.harness.store import read_rows

    flags = ["--quick", "--out", str(tmp_path), "--jobs", "1", "--no-progress"]
    assert contextual.main(flags) == 0
    first = (tmp_path / "results.csv").read_text()
    stored = {r.key: r.to_json() for r in read_rows(tmp_path / contextual.STORE_NAME)}
    assert len(stored) == 1 + 2 * 3 + 1  # the policy, IGWO on 3 held-out tasks at 2 budgets, IGWO on the nominal
    capsys.readouterr()
    assert contextual.main([*flags, "--resume"]) == 0
    assert "8 cells (8 already stored)" in capsys.readouterr().out
    assert (tmp_path / "results.csv").read_text() == first
    assert {r.key: r.to_json() for r in read_rows(tmp_path / contextual.STORE_NAME)} == stored


def test_tuner_names_are_case_insensitive_and_a_misspelling_gets_a_did_you_mean(tmp_path, capsys):
    from tuners import make_tuner
    from tuners.contract.registry import resolve_tuner

    assert resolve_tuner("IGWO") == "igwo" and resolve_tuner("Random") == "random"
    assert make_tuner("PSO", seed=0).name == "pso"
    with pytest.raises(ValueError, match=r"unknown tuner 'igow'; did you mean 'igwo'\? \(available: "):
        make_tuner("igow")
    with pytest.raises(SystemExit) as exc:
        compare.main(["--tuners", "Randon", "--seeds", "0", "--budget", "4", "--out", str(tmp_path)])
    assert exc.value.code == 2
    assert "--tuners: unknown tuner 'Randon'; did you mean 'random'?" in capsys.readouterr().err
    _, plan = compare.parse_args(["--tuners", "RANDOM,Sobol", "--seeds", "0", "--budget", "4", "--out", str(tmp_path)])
    assert sorted({c.tuner for c in plan}) == ["random", "sobol"]


def test_a_tuner_that_never_sees_a_finite_cost_warns():
    from tuners import make_tuner

    bounds = np.array([[0.0, 1.0], [0.0, 1.0]])
    with pytest.warns(RuntimeWarning, match="none of its 40 evaluations gave a finite cost"):
        result = make_tuner("pso", seed=0).minimize(lambda x: np.full(len(x), np.nan), bounds, 40)
    assert result.best_cost == np.inf
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a finite cost anywhere: no warning
        make_tuner("pso", seed=0).minimize(lambda x: np.where(x[:, 0] > 0.5, 1.0, np.nan), bounds, 40)


def test_a_row_records_the_cpu_model_and_the_flags_that_move_last_bits(tmp_path):
    from tuners.harness.provenance import NUMERIC_FLAGS, cpu_identity, provenance

    info = tmp_path / "cpuinfo"
    block = "model name\t: Test CPU 9000\nflags\t\t: fpu sse2 avx2 fma avx512f tsc\n"
    info.write_text(f"processor\t: 0\n{block}\nprocessor\t: 1\n{block}")
    got = cpu_identity(info)
    assert got["cpu_model"] == "Test CPU 9000" and got["cpu_flags"] == ["sse2", "avx2", "fma", "avx512f"]
    other = tmp_path / "other"
    other.write_text(info.read_text().replace(" avx512f", ""))
    assert cpu_identity(other)["cpu_flags_sha"] != got["cpu_flags_sha"]
    assert set(cpu_identity(tmp_path / "absent")) == {"cpu_model"}  # no cpuinfo: the model from platform alone
    machine = provenance()["machine"]
    assert "cpu_model" in machine and set(machine.get("cpu_flags", [])) <= set(NUMERIC_FLAGS)


def test_the_vector_env_handed_to_sb3_names_the_adapter():
    pytest.importorskip("stable_baselines3")
    import gymnasium as gym
    from stable_baselines3 import PPO

    envs = gym.make_vec("WMRTrack-v0", num_envs=2)
    with pytest.raises(ValueError, match=r"SB3VecEnvAdapter"):
        PPO("MlpPolicy", envs)
    from tuners.algorithms.one_step_env import SB3VecEnvAdapter

    PPO("MlpPolicy", SB3VecEnvAdapter(envs), n_steps=2, batch_size=2)  # the adapter is what it takes


def test_compare_runs_the_studys_problems_on_either_twin(tmp_path):
    """--tasks takes the study's problems: their controller, box and limit, under their own names."""
    from tuners.harness.problems import PROBLEMS, WIDE_BOUNDS

    out = tmp_path / "run"
    argv = ["--tuners", "random", "--tasks", "bsc_figure8,wide_figure8", "--seeds", "0", "--budget", "4"]
    assert compare.main([*argv, *FAST, "--noisy", "--jobs", "1", "--out", str(out)]) == 0
    rows = {r.task: r for r in read_rows(out / "leaderboard.sqlite")}
    assert set(rows) == {"bsc_figure8", "wide_figure8"}
    bsc, wide = rows["bsc_figure8"], rows["wide_figure8"]
    assert len(bsc.best_x) == len(wmr_gym.controller_spec("bsc_fopid").param_names) == 13
    # the noisy run's score is its final gains on the deterministic twin of the study's own problem
    options = PROBLEMS["bsc_figure8"].options()
    twin = wmr_gym.make_objective("figure8", **{**options, "sim": {**options["sim"], "dt": 0.1}})
    assert twin(np.array([bsc.best_x]))[0] == bsc.best_cost
    lo, hi = np.array(WIDE_BOUNDS).T
    assert np.all((np.array(wide.best_x) >= lo) & (np.array(wide.best_x) <= hi))
    assert wide.extra["constraints"]["limits"] == {"peak_force": 60.0}
    assert "noisy_best_cost" in wide.extra


def test_compare_refuses_a_paper_warm_start_on_a_study_problem(capsys):
    with pytest.raises(SystemExit) as exc:
        compare.main(["--tasks", "wide_figure8", "--x0", "paper", "--tuners", "random"])
    assert exc.value.code == 2
    assert "--x0 warm-starts the paper's 11 gains" in capsys.readouterr().err
