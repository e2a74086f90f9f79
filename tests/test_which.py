"""``python -m tuners.which``: the "which controller for my robot" table, its scores kept, its bad flags."""

from __future__ import annotations

import csv

import pytest

from tuners.experiments import which


def test_quick_which_writes_the_table_and_a_rerun_scores_nothing_again(tmp_path, capsys):
    out = tmp_path / "which"
    argv = ["--quick", "--controllers", "stanley", "--tasks", "circle", "--out", str(out), "--jobs", "1",
            "--no-progress"]  # fmt: skip
    assert which.main(argv) == 0
    first = capsys.readouterr().out
    assert "scoring stanley on circle (1/1)" in first
    rows = list(csv.DictReader((out / "which.csv").open()))
    assert [(r["controller"], r["gains"], r["task"], r["timed"]) for r in rows] == [
        ("stanley", "tuned (median of 1 seed)", "circle", "numpy law")
    ]
    row = rows[0]
    assert int(row["robust_k"]) == 4 and 0 <= int(row["robust_diverged"]) <= 4
    assert 0 < float(row["step_us_p50"]) <= float(row["step_us_p95"]) <= float(row["step_us_p99"])
    assert float(row["peak_torque"]) <= 5.0 + 1e-9  # the motors saturate at 5 N m
    report = (out / "report.md").read_text()
    assert (
        "| stanley | tuned (median of 1 seed) | circle |" in report and "MPPI per control step" not in report
    )  # --quick leaves MPPI out
    assert which.main([*argv, "--resume"]) == 0
    assert "scoring" not in capsys.readouterr().out
    assert list(csv.DictReader((out / "which.csv").open())) == rows


@pytest.mark.parametrize(
    ("argv", "message"),
    [(["--controllers", "nope"], "unknown or missing"), (["--budget", "0"], "--budget"),
     (["--robust-k", "0"], "--robust-k"), (["--nmpc-robust-k", "0"], "--nmpc-robust-k"),
     (["--nmpc-tasks", "circle"], "--nmpc-tasks must be among --tasks"), (["--seeds", "x"], "--seeds")],
)  # fmt: skip
def test_bad_flags_exit_2_with_a_message(argv, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        which.main([*argv, "--out", str(tmp_path / "w")])
    assert exc.value.code == 2 and message in capsys.readouterr().err


def test_the_report_says_on_how_many_scenarios_the_nmpc_was_scored():
    from tuners.reporting.which import to_markdown

    row = {"controller": "nmpc", "task": "s_shape", "cost": 1e-3, "rms_cm": 1.0, "peak_torque": 5.0,
           "robust_diverged": 0, "robust_k": 4, "robust_worst_rms_cm": 1.0, "timed": "CasADi solve",
           "step_us_p50": 1.0, "step_us_p95": 2.0, "step_us_p99": 3.0}  # fmt: skip
    said = to_markdown([{**row, "predicts": "no_slip"}], budget=300, seeds=[0])
    assert "predicting with the physical plant's no-slip model" in said
    assert "on the first 4 of the robust scenarios." in said
    assert "predicting with eq. 22," in to_markdown([row], budget=300, seeds=[0])  # a row from before the model
    assert "NMPC" not in to_markdown([{**row, "controller": "stanley"}], budget=300, seeds=[0])
