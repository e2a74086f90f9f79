"""python -m tuners.study: its grid, its bad input, its statistics, its timing, and the quick preset end to end."""

import re
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from tuners.analysis import study as study_tables
from tuners.contract.registry import make_tuner
from tuners.experiments import study
from tuners.experiments.study_settings import CANDIDATES, METHODS, UNAVAILABLE
from tuners.harness.rows import CPU_SECONDS, LeaderboardRow
from wmr_gym import make_objective, make_problem
from wmr_gym.objective import Objective
from wmr_gym.problem import SimClock

ROOT = Path(__file__).resolve().parents[1]


def row(method, task, budget, cost, seed=0, history=None, seconds=None):
    return LeaderboardRow(
        tuner=method,
        task=task,
        seed=seed,
        budget=budget,
        best_cost=cost,
        evaluations=budget,
        wall_time=1.0,
        metrics={"mse": [0.0, 0.0, 0.0]},
        best_x=[0.0],
        history=history or [[1, 2 * cost], [budget, cost]],
        extra={"history_seconds": seconds or [0.0, 1.0]},
    )


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--preset", "huge"], "unknown preset 'huge'; valid: quick, full"),
        (["--card-starts", "1"], "--card-starts must be >= 2"),
        (["--methods", "nope"], "\\['nope'\\] not in the preset"),
        (["--budgets", "300,7"], "\\[7\\] not in the preset \\(valid: 100, 300\\)"),
        (["--budgets", "a,b"], "not a list of numbers"),
        (["--tasks", "moon"], "\\['moon'\\] not in the preset"),
        (["--jobs", "0"], "--jobs must be >= 1"),
    ],
)
def test_bad_flags_exit_2_with_a_message_before_any_work(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        study.parse_args(argv)
    assert exc.value.code == 2
    assert re.search(message, capsys.readouterr().err)


def test_cells_below_a_minimum_or_above_a_cap_are_reported_not_run():
    cells, skipped = study.study_cells(study.PRESETS["quick"])
    assert {(s.method, s.budget) for s in skipped} == {("sac", 100), ("td3", 100)}
    assert all("below its minimum budget of 265" in s.reason for s in skipped)
    assert not {c.method for c in cells} & {"gradient", "difftune"}  # the quick preset leaves them out
    assert not [c for c in cells if c.method in ("sac", "td3") and c.budget == 100]
    full_cells, full_skipped = study.study_cells(study.PRESETS["full"])
    assert {s.budget for s in full_skipped if s.method == "tpe"} == {3000, 10000, 30000}
    assert {c.budget for c in full_cells if c.method == "tpe"} == {300, 1000}
    assert {c.budget for c in full_cells if c.method == "gradient"} == {300, 1000, 3000}
    assert all("value and gradient" in s.reason for s in full_skipped if s.method in ("gradient", "difftune"))
    per_budget = {b: len({c.seed for c in full_cells if c.budget == b and c.method == "igwo"}) for b in (300, 30000)}
    assert per_budget == {300: 30, 30000: 5}
    assert len({c.key for c in full_cells}) == len(full_cells)


def test_every_method_has_candidates_and_the_search_budget_is_equal():
    assert set(CANDIDATES) == set(METHODS) and "ngopt" in METHODS and not UNAVAILABLE
    cells = study.search_cells()
    per_method = {m: sum(c.budget for c in cells if c.method == m) for m in METHODS}
    assert len(set(per_method.values())) == 1  # the same search budget for each method
    for m in METHODS:  # every candidate builds (bad options would fail here, not in a worker)
        for options in CANDIDATES[m]:
            make_tuner(m, seed=0, **options)


def test_headline_and_crossovers_from_known_rows():
    rows = []
    for task in ("a", "b"):
        for seed in range(4):
            for budget, ppo, igwo in ((100, 3.0, 2.0), (1000, 1.5, 1.8), (10000, 1.0, 1.6)):
                rows += [row("ppo", task, budget, ppo, seed), row("igwo", task, budget, igwo, seed)]
                rows.append(row("random", task, budget, 4.0, seed))
    head = study_tables.headline(rows)
    assert head[100]["igwo"][0] < head[100]["ppo"][0] and head[10000]["ppo"][0] < head[10000]["igwo"][0]
    found = {
        (rl, other): (first, stays) for rl, other, first, stays in study_tables.crossovers(head, study.report_context())
    }
    assert found[("ppo", "igwo")] == (1000, True)
    assert found[("ppo", "random")] == (100, True)


def test_time_to_targets_reads_the_histories_and_their_seconds():
    best = 1.0
    rows = [
        row("igwo", "t", 100, best, 0, [[1, 3.0], [40, 1.04], [90, best]], [0.0, 0.4, 0.9]),
        row("igwo", "t", 100, 1.1, 1, [[1, 3.0], [50, 1.1]], [0.0, 0.5]),
        row("ppo", "t", 100, 1.5, 0, [[1, 3.0], [100, 1.5]], [0.0, 2.0]),
    ]
    ttt = study_tables.time_to_targets(rows)
    assert ttt[("t", "igwo")][0.01] == (1, 90.0, 0.9)
    assert ttt[("t", "igwo")][0.05] == (1, 40.0, 0.4)
    assert ttt[("t", "igwo")][0.2] == (2, 45.0, 0.45)
    assert ttt[("t", "ppo")][0.2][0] == 0


def test_compute_per_problem_sums_cpu_seconds_else_wall_times_and_lists_unstored_problems():
    rows = [row("igwo", "a", 100, 1.0, seed) for seed in range(3)] + [row("ppo", "a", 100, 1.0)]
    rows[-1] = replace(rows[-1], wall_time=9.0, extra={**rows[-1].extra, CPU_SECONDS: 5.0})  # contended: cpu < wall
    got = study_tables.compute_per_problem(rows, {"a": 10, "b": 4})
    assert (got["a"].cells, got["a"].planned, got["a"].core_seconds) == (4, 10, 8.0)
    assert got["a"].shares == (("ppo", 5.0 / 8.0), ("igwo", 3.0 / 8.0))
    assert (got["b"].cells, got["b"].planned, got["b"].core_seconds, got["b"].shares) == (0, 4, 0.0, ())


def test_compute_left_prices_a_missing_cell_at_its_method_largest_budget_else_its_problem():
    rows = [replace(row("tpe", "a", 100, 1.0, seed), wall_time=w) for seed, w in enumerate((1.0, 2.0, 3.0))]
    rows += [replace(row("tpe", "a", 1000, 1.0), wall_time=40.0)]  # 40 ms an evaluation at its largest budget
    rows += [replace(row("de", "a", 100, 1.0), wall_time=0.5)]
    missing = [("a", "tpe", 3000), ("a", "tpe", 3000), ("a", "ppo", 1000), ("b", "de", 100)]
    got = study_tables.compute_left(rows, missing)
    # tpe at 3,000 from its 1,000-episode cell: 2 x 120 s; ppo from the problem's median (10 ms) x 1,000
    per_eval = np.median([w / e for w, e in ((1.0, 100), (2.0, 100), (3.0, 100), (40.0, 1000), (0.5, 100))])
    assert got["a"][0] == 3 and got["a"][1] == pytest.approx(2 * 120.0 + 1000 * per_eval)
    assert got["b"][0] == 1 and np.isnan(got["b"][1])  # nothing stored on b: nothing to estimate from
    assert study_tables.compute_left(rows, []) == {}


def test_cell_stats_count_the_runs_whose_final_gains_diverge():
    rows = []
    for seed, diverged in enumerate((True, False, False, False)):
        r = row("de", "a", 100, 33.0 if diverged else 1.0, seed)
        extra = {**r.extra, "unseen_mean": 2.0, "nominal_cost": r.best_cost}
        rows.append(replace(r, metrics={"diverged": diverged, "mse": [0.0] * 3}, extra=extra))
    rows.append(replace(rows[1], tuner="pso"))
    stats = study_tables.cell_stats(rows)
    assert stats[("a", "de", 100)].diverged_share == 0.25
    assert stats[("a", "pso", 100)].diverged_share == 0.0


def test_the_report_names_the_budgets_that_hold_part_of_their_cells(tmp_path):
    from tuners.reporting.study import write_study_report

    rows = []
    for method in ("igwo", "random"):
        for budget, seeds in ((100, 3), (300, 1)):
            for seed in range(seeds):
                r = row(method, "s_shape", budget, 1.0 + seed + (method == "random"), seed)
                extra = {**r.extra, "unseen_mean": 2.0, "nominal_cost": r.best_cost, "tuner_seconds": 0.1,
                         "sim_seconds": 0.5, "sim_episodes": budget}  # fmt: skip
                rows.append(replace(r, extra=extra, metrics={"diverged": False, "mse": [0.0] * 3}))
    planned = {(task, b): 6 for task in ("s_shape", "robust") for b in (100, 300)}
    preset = study.PRESETS["quick"]
    missing = [("s_shape", "igwo", 300), ("s_shape", "igwo", 300), ("robust", "igwo", 100)]
    text = write_study_report(rows, preset, [], tmp_path, study.report_context(), wall_time=1.0, frozen=True,
                              planned=planned, missing=missing)  # fmt: skip
    assert "Budgets with only part of their cells stored so far: 100 (6 of 12 cells); 300 (2 of 12 cells)." in text
    # 1 s a cell of 300 evaluations: two more of them take 2 s
    assert "| s_shape | 8 | 12 | 0.00 | igwo 50%, random 50% | 2 | 0.00 |" in text
    assert "| robust | 0 | 12 | 0.00 | - | 1 | ? |" in text
    assert "Left in all: 2 cells, about 0.0 core-hours, and 1 cell with nothing to estimate from." in text
    assert "Random search is not stored" not in text  # it ran at every budget of s_shape
    text = write_study_report([r for r in rows if (r.tuner, r.budget) != ("random", 300)], preset, [], tmp_path,
                              study.report_context(), wall_time=1.0, frozen=True)  # fmt: skip
    assert "Random search is not stored on every problem at 300 episodes: there 1 is the worst" in text


def test_the_reports_first_lines_sum_core_hours_not_wall_hours(tmp_path):
    from tuners.reporting.study import write_study_report

    rows = []
    for seed in range(4):  # a contended grid: 3,600 s of wall, 1,800 s of CPU a cell; one older row, wall only
        r = row("igwo" if seed else "random", "s_shape", 100, 1.0 + seed, seed)
        extra = {**r.extra, "unseen_mean": 2.0, "nominal_cost": r.best_cost, "tuner_seconds": 0.1,
                 "sim_seconds": 0.5, "sim_episodes": 100, **({CPU_SECONDS: 1800.0} if seed < 3 else {})}  # fmt: skip
        rows.append(replace(r, wall_time=3600.0, extra=extra, metrics={"diverged": False, "mse": [0.0] * 3}))
    text = write_study_report(rows, study.PRESETS["quick"], [], tmp_path, study.report_context(), wall_time=1.0,
                              frozen=True)  # fmt: skip
    assert "the cells' own tuning took 2.5 core-hours (see Compute per problem)" in text.splitlines()[2]


def test_a_budget_without_random_search_on_every_problem_is_named():
    rows = [row("random", task, 100, 2.0) for task in ("a", "b")] + [row("de", "a", 300, 1.0)]
    rows += [row("random", "a", 300, 2.0), row("de", "b", 300, 1.0), row("de", "c", 1000, 1.0)]
    assert study_tables.unreferenced_budgets(rows) == [300, 1000]  # b lacks it at 300, c at 1,000
    rows += [row("random", "b", 300, float("inf")), row("random", "c", 1000, 3.0)]  # a non-finite one counts not
    assert study_tables.unreferenced_budgets(rows) == [300]


def test_the_clock_counts_every_simulated_episode():
    from dataclasses import replace

    clock = SimClock()
    f = Objective(replace(make_problem("s_shape"), clock=clock))
    rng = np.random.default_rng(0)
    x = f.bounds[:, 0] + rng.random((5, f.dim)) * (f.bounds[:, 1] - f.bounds[:, 0])
    np.testing.assert_array_equal(f(x), make_objective("s_shape")(x))  # the clock changes nothing
    assert clock.episodes == 5 and clock.seconds > 0


def test_a_result_has_a_time_beside_each_history_row():
    f = make_objective("s_shape", sim={"dt": 0.05})
    res = make_tuner("pso", seed=0, population=10).minimize(f, f.bounds, 60)
    assert res.history_seconds.shape == (res.history.shape[0],)
    assert np.all(np.diff(res.history_seconds) >= 0) and res.history_seconds[-1] <= res.wall_time


@pytest.mark.slow
def test_a_study_cell_separates_the_tuners_compute_from_the_simulators():
    cell = study.StudyCell("sac", "s_shape", 0, 300, {}, test_k=4)
    r = study.run_study_cell(cell)
    e = r.extra
    assert e["sim_episodes"] == r.evaluations and 0 < e["sim_seconds"] < r.wall_time
    assert e["tuner_seconds"] == pytest.approx(r.wall_time - e["sim_seconds"])
    assert len(e["history_seconds"]) == len(r.history) and e["unseen_mean"] > 0
    robust = study.run_study_cell(study.StudyCell("igwo", "robust", 0, 40, {"population": 10}, robust_k=3, test_k=4))
    assert robust.extra["sim_episodes"] == 3 * robust.evaluations


@pytest.mark.slow
def test_the_quick_preset_runs_reports_and_resumes(tmp_path):
    """The time is printed, not bounded: a loaded machine took 243 s where an idle one takes 67 (README)."""
    out = tmp_path / "study"
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "tuners.study", "--preset", "quick", "--out", str(out), "--no-progress"]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    wall = time.perf_counter() - t0
    assert done.returncode == 0, done.stderr[-2000:]
    print(f"STUDY quick preset: {wall:.1f} s wall")
    text = (out / "report.md").read_text()
    for section in ("## Headline", "## Crossovers", "## Episodes and seconds", "## Compute per evaluation",
                    "## Compute per problem", "unseen robust scenarios", "## Cells not run"):  # fmt: skip
        assert section in text
    assert "sac, s_shape, 100: below its minimum budget of 265" in text
    # tasks x (methods x budgets, less SAC's and TD3's below their minimum), without the gradient tuners
    runs = 2 * ((len(METHODS) - 2) * 2 - 2)
    assert len((out / "study.csv").read_text().splitlines()) == 1 + runs
    for name in ("budget_s_shape.png", "budget_robust.png", "profiles_300.png", "ecdf_s_shape_300.png"):
        assert (out / name).stat().st_size > 5_000
    again = subprocess.run([*cmd, "--resume"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and f"({3 * runs} already stored)" in again.stdout


@pytest.mark.parametrize("task", ["s_shape", "wide_s_shape"])
def test_a_gradient_tuner_gets_exact_gradients_in_a_study_cell(task):
    """On the paper's box and on the wide box (log scales, a force limit under Deb's rules) alike."""
    cell = study.StudyCell("gradient", task, 0, 12, {}, test_k=2)
    row = study.run_study_cell(cell)
    assert row.evaluations == 12 and row.extra["gradient"] == "exact"
    assert row.extra["sim_seconds"] > 0 and np.isfinite(row.best_cost)
