"""Anytime statistics, the across-task aggregate, and the IOHprofiler and CSV exports."""

import csv
import math

import numpy as np
import pytest

from tuners.analysis.anytime import N_TARGETS, ecdf, ert, median_band, runtimes, targets_for
from tuners.analysis.scores import normalised_scores, stratified_iqm
from tuners.experiments import compare
from tuners.harness.rows import LeaderboardRow
from tuners.harness.store import read_rows
from tuners.reporting.anytime import anytime_markdown, plot_anytime
from tuners.reporting.scores import aggregate_markdown, plot_profiles


def row(tuner, seed, history, task="t", budget=10):
    h = [[float(e), float(c)] for e, c in history]
    return LeaderboardRow(
        tuner=tuner,
        task=task,
        seed=seed,
        budget=budget,
        best_cost=h[-1][1],
        evaluations=budget,
        wall_time=1.0,
        metrics={"mse": [0.0, 0.0, 0.0]},
        best_x=[0.0] * 3,
        history=h,
    )


def test_runtimes_and_ert_by_hand():
    targets = np.array([4.0, 2.0, 0.5])
    rt, hit = runtimes([[1, 5.0], [3, 3.0], [6, 1.0], [10, 1.0]], targets, 10)
    np.testing.assert_array_equal(rt, [3, 6, 10])
    np.testing.assert_array_equal(hit, [True, True, False])
    rows = [row("a", 0, [[1, 5.0], [3, 3.0], [6, 1.0], [10, 1.0]]), row("a", 1, [[1, 5.0], [10, 5.0]])]
    # target 4: run 0 at 3, run 1 never (10 spent): (3 + 10) / 1; target 0.5: no hit
    np.testing.assert_array_equal(ert(rows, targets), [13.0, 16.0, np.inf])
    np.testing.assert_allclose(ecdf(rows, targets, np.array([2.0, 3.0, 6.0, 10.0])), [0, 1 / 6, 2 / 6, 2 / 6])


def test_targets_span_random_search_to_the_best_found():
    rows = [row("random", s, [[1, 8.0 + s]]) for s in range(3)] + [row("gwo", 0, [[1, 9.0], [5, 1.0]])]
    t = targets_for(rows)
    assert t.values.size == N_TARGETS and t.values[0] == pytest.approx(9.0) and t.values[-1] == 1.0
    assert "random" in t.easy_from
    t2 = targets_for([r for r in rows if r.tuner == "gwo"] + [row("pso", 0, [[1, 4.0]])])
    assert t2.values[0] == pytest.approx(4.0) and "worst tuner" in t2.easy_from
    assert targets_for([row("x", 0, [[1, float("inf")]])]) is None


def test_median_band_holds_the_median():
    curves = np.random.default_rng(0).normal(size=(31, 5))
    med, lo, hi = median_band(curves)
    assert np.all(lo <= med) and np.all(med <= hi) and np.all(hi - lo > 0)


def test_aggregate_normalises_per_task_and_leaves_out_partial_tuners(tmp_path):
    rows = []
    for task, scale in (("a", 1.0), ("b", 100.0)):
        rows += [row("random", s, [[1, 10 * scale]], task=task) for s in range(4)]
        rows += [row("gwo", s, [[1, 10 * scale], [5, (1 + 0.1 * s) * scale]], task=task) for s in range(4)]
    rows.append(row("pso", 0, [[1, 2.0]], task="a"))  # only on one task
    scores = normalised_scores(rows)[10]
    np.testing.assert_allclose(scores["random"]["b"], [1, 1, 1, 1])
    np.testing.assert_allclose(scores["gwo"]["a"], np.array([0, 0.1, 0.2, 0.3]) / 9)
    point, lo, hi = stratified_iqm(scores["gwo"])
    assert lo <= point <= hi
    md = aggregate_markdown(rows)
    assert "left out (not run on every task of this budget): pso" in md and "| gwo | 8 |" in md
    assert plot_profiles(rows, 10, tmp_path / "p.png").stat().st_size > 0


def test_anytime_table_and_plots(tmp_path):
    rows = [row("gwo", s, [[1, 9.0], [4, 2.0], [10, 1.0]]) for s in range(3)] + [row("random", 0, [[1, 9.0]])]
    md = anytime_markdown(rows)
    assert "| gwo | 3 |" in md and "| random | 1 | inf | inf | inf |" in md
    paths = plot_anytime(rows, "t", 10, tmp_path)
    assert [p.name for p in paths] == ["ecdf_t_10.png", "fixed_budget_t_10.png"]
    assert all(p.stat().st_size > 0 for p in paths)


@pytest.mark.slow
def test_compare_exports_ioh_files_that_iohinspector_reads_back(tmp_path):
    import iohinspector as ii  # the 'bench' extra, part of the test install
    import polars as pl

    argv = ["--tuners", "gwo,random", "--tasks", "circle", "--seeds", "0-2", "--budget", "30", "--dt", "0.1"]
    argv += ["--out", str(tmp_path), "--jobs", "1", "--no-progress", "--export", "ioh,csv"]
    assert compare.main(argv) == 0
    rows = read_rows(tmp_path / "leaderboard.sqlite")
    dm = ii.DataManager()
    for tuner in ("gwo", "random"):
        dm.add_folder(str(tmp_path / "ioh" / tuner))
    ov = dm.overview.sort(["algorithm_name", "run_id"])
    assert ov.height == len(rows) == 6
    assert set(ov["evals"].to_list()) == {30}
    stored = sorted((r.tuner, r.seed, r.best_cost) for r in rows)
    assert ov["best_y"].to_list() == pytest.approx([c for _, _, c in stored])
    data = dm.load(monotonic=True)
    assert data.height >= 6 and data.group_by("data_id").agg(pl.col("evaluations").min())["evaluations"].max() == 1
    with open(tmp_path / "best_so_far.csv") as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == 6 * 30
    last = {(t["tuner"], int(t["seed"])): float(t["best_so_far"]) for t in table if t["evaluation"] == "30"}
    assert last == {(r.tuner, r.seed): r.best_cost for r in rows}
    assert all(math.isfinite(float(t["best_so_far"])) for t in table)  # the first evaluation is logged
    assert (tmp_path / "ecdf_circle_30.png").exists() and (tmp_path / "profiles_30.png").exists()
    assert "## Anytime performance" in (tmp_path / "summary.md").read_text()


def test_bad_export_format_exits_2(capsys):
    with pytest.raises(SystemExit) as exc:
        compare.main(["--export", "parquet"])
    assert exc.value.code == 2 and "valid: jsonl, csv, ioh" in capsys.readouterr().err


@pytest.mark.slow
def test_bbob_quick_cross_check_writes_its_report(tmp_path, global_rng_guard):
    from tuners.experiments import bbob

    assert bbob.main(["--quick", "--out", str(tmp_path), "--jobs", "1", "--no-progress"]) == 0
    report = (tmp_path / "report.md").read_text()
    assert "## gwo (ours) against mealpy_gwo" in report and "## pso (ours) against pyswarms_pso" in report
    with open(tmp_path / "results.csv") as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == 4 * 3 * 8  # functions x runs x algorithms
    assert all(int(t["evaluations"]) == int(t["budget"]) == 100 for t in table)
    assert all(float(t["precision"]) >= 0 for t in table)
    import iohinspector as ii

    dm = ii.DataManager()
    for folder in sorted((tmp_path / "ioh").iterdir()):
        dm.add_folder(str(folder))
    assert dm.overview.height == len(table)


def test_bbob_rejects_bad_arguments(capsys):
    from tuners.experiments import bbob

    for argv in (["--functions", "0-3"], ["--runs", "1"], ["--jobs", "0"]):
        with pytest.raises(SystemExit) as exc:
            bbob.main(argv)
        assert exc.value.code == 2


def test_a_figure_with_no_labelled_series_saves_without_a_legend(tmp_path):
    import warnings

    from tuners.reporting.plotting import new_axes, save

    fig, ax = new_axes()
    ax.plot([1, 2, 3], [3.0, 2.0, 1.0])  # one unlabelled series, as a partial grid's figure can hold
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # matplotlib warns "No artists with labels found to put in legend"
        path = save(fig, ax, tmp_path / "one.png", xlabel="x", ylabel="y", title="t")
    assert path.stat().st_size > 0 and ax.get_legend() is None
    fig, ax = new_axes()
    ax.plot([1, 2], [1.0, 2.0], label="igwo")
    save(fig, ax, tmp_path / "two.png", xlabel="x", ylabel="y", title="t")
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["igwo"]
