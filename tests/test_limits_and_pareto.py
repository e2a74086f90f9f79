"""python -m tuners.limits and python -m tuners.pareto: their files, their numbers, their bad input."""

import csv
import re

import numpy as np
import pytest

from tuners.experiments import limits, pareto


def read_csv(path):
    with path.open() as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow
def test_limits_quick_writes_the_table_and_its_report(tmp_path, capsys):
    out = tmp_path / "lim"
    assert limits.main(["--quick", "--out", str(out), "--jobs", "1", "--no-progress", "--no-nmpc"]) == 0
    rows = read_csv(out / "limits.csv")
    # 2 controllers x 1 task x 2 limits x 3 settings
    assert len(rows) == 12 and {r["setting"] for r in rows} == set(limits.SETTINGS)
    for r in rows:
        assert int(r["runs"]) == 1
        if r["setting"] == "saturating":  # the actuator clips: within the limit by construction
            assert r["feasible"] == "1" and float(r["least_peak"]) <= float(r["limit"])
        if r["feasible"] == "0":
            assert r["best_cost"] == "" and float(r["least_peak"]) > float(r["limit"])
    text = (out / "report.md").read_text()
    assert "Winner:" in text and "## s_shape, saturating" in text
    compute = text.split("## Compute per control step")[1].splitlines()
    timed = [line.split(" | ") for line in compute if line.startswith("| lqr_fopid") or line.startswith("| kanayama")]
    assert len(timed) == 2 and all(t[1] == "numpy law" and 0 < float(t[2]) <= float(t[4].rstrip(" |")) for t in timed)
    # rerun with --resume: nothing is run again, the same table comes out
    before = (out / "limits.csv").read_text()
    assert limits.main(["--quick", "--out", str(out), "--jobs", "1", "--no-progress", "--resume", "--no-nmpc"]) == 0
    assert "(12 already stored)" in capsys.readouterr().out
    assert (out / "limits.csv").read_text() == before


@pytest.mark.slow
def test_limits_sets_the_nmpc_with_hard_bounds_beside_the_tuned_controllers(tmp_path):
    pytest.importorskip("casadi")
    out = tmp_path / "lim"
    argv = ["--quick", "--settings", "saturating", "--limits", "5,50", "--out", str(out), "--jobs", "1"]
    assert limits.main([*argv, "--no-progress", "--nmpc"]) == 0
    nmpc = [r for r in read_csv(out / "limits.csv") if r["controller"] == limits.NMPC_LABEL]
    assert [float(r["limit"]) for r in nmpc] == [5.0, 50.0]
    for r in nmpc:  # a hard bound of every solve and a saturating actuator: never above the limit
        assert float(r["least_peak"]) <= float(r["limit"]) * (1 + 1e-9)
    assert f"| {limits.NMPC_LABEL} |" in (out / "report.md").read_text()


def test_limits_winner_is_the_lowest_median_feasible_cost():
    e = limits.LimitEntry
    entries = [
        e("a", "t", 5.0, "feasibility", 3, 3, 1.0, 2.0, (0, 0, 0), 4.0),
        e("b", "t", 5.0, "feasibility", 3, 1, 0.5, 1.5, (0, 0, 0), 4.0),
        e("c", "t", 5.0, "feasibility", 3, 0, None, None, None, 7.0),
        e("c", "t", 9.0, "feasibility", 3, 0, None, None, None, 9.5),
    ]
    assert limits.winners(entries) == {("t", 5.0, "feasibility"): "b", ("t", 9.0, "feasibility"): None}


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--limits", "5,-1"], "finite and > 0"),
        (["--limits", "5,nan"], "finite and > 0"),
        (["--limits", "five"], "not a number"),
        (["--controllers", "lqr_fopid,nope"], "unknown \\['nope'\\]; valid: "),
        (["--settings", "hope"], "valid: feasibility, penalty, saturating"),
        (["--metric", "peak_speed"], "invalid choice"),
        (["--budget", "0"], "--budget must be >= 1"),
        (["--tuner", "nope"], "unknown tuner"),
    ],
)
def test_limits_bad_flags_exit_2_with_a_message(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        limits.parse_args(argv)
    assert exc.value.code == 2
    assert re.search(message, capsys.readouterr().err)


def test_hypervolume_of_a_staircase_is_its_area():
    ref = np.array([0.0, 10.0])  # (log10 cost, torque)
    cost = np.array([1e-3, 1e-2])  # log10: -3, -2
    torque = np.array([8.0, 4.0])
    # union of [-3, 0] x [8, 10] and [-2, 0] x [4, 10]: 3*2 + 2*4 = 14
    assert pareto.hypervolume(cost, torque, ref) == pytest.approx(14.0)
    assert pareto.hypervolume(np.array([10.0]), np.array([1.0]), ref) == 0.0  # beyond the reference: nothing


@pytest.mark.slow
def test_pareto_quick_writes_fronts_hypervolumes_and_the_figure(tmp_path):
    out = tmp_path / "par"
    assert pareto.main(["--quick", "--out", str(out), "--jobs", "1", "--no-progress"]) == 0
    fronts = read_csv(out / "fronts.csv")
    assert {(r["front"], r["source"]) for r in fronts} == {(f, s) for f in pareto.FRONTS for s in ("nsga2", "sweep")}
    for front in pareto.FRONTS:  # every front is non-dominated in (cost, its metric)
        for source in ("nsga2", "sweep"):
            pts = np.array(
                [[float(r["cost"]), float(r[front])] for r in fronts if (r["front"], r["source"]) == (front, source)]
            )
            for p in pts:
                assert not np.any(np.all(pts <= p, axis=1) & np.any(pts < p, axis=1))
    hv = read_csv(out / "hypervolume.csv")
    assert len(hv) == 4 and all(float(r["hypervolume"]) > 0 for r in hv)
    assert (out / "pareto_s_shape.png").stat().st_size > 10_000
    assert "Hypervolume in (log10 cost, peak torque N m) against (-2, 500)" in (out / "report.md").read_text()


@pytest.mark.slow
def test_pareto_says_when_nothing_is_feasible_and_names_the_least_violating_run(tmp_path):
    out = tmp_path / "par"
    code = pareto.main(["--quick", "--sweep", "1,2", "--out", str(out), "--jobs", "1", "--no-progress"])
    assert code == 0
    text = (out / "report.md").read_text()
    assert "the sweep front is empty: no run met its torque limit; the least-violating run (limit" in text
    assert {r["source"] for r in read_csv(out / "fronts.csv")} == {"nsga2"}


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--sweep", "0"], "finite and > 0"),
        (["--tasks", "moon"], "unknown \\['moon'\\]"),
        (["--controller", "nope"], "unknown controller"),
        (["--ref-torque", "-5"], "--ref-torque must be finite and > 0"),
        (["--nsga-population", "1"], "--nsga-population >= 2"),
    ],
)
def test_pareto_bad_flags_exit_2_with_a_message(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        pareto.parse_args(argv)
    assert exc.value.code == 2
    assert re.search(message, capsys.readouterr().err)
