"""python -m tuners.transfer: its summary, its flags, and a quick run end to end."""

import pytest

from tuners.analysis.transfer import TransferRecord, summarise_transfer
from tuners.experiments import transfer


def _record(seed, tuned_on, eq22, mujoco):
    return TransferRecord("lqr_fopid", "s_shape", "pso", seed, tuned_on, {"eq22": eq22, "mujoco": mujoco})


def test_the_summary_counts_divergences_and_takes_peaks_of_the_runs_that_tracked():
    ok = {"cost": 1e-3, "diverged": False, "peak_torque": 2.0}
    bad = {"cost": 35.0, "diverged": True, "peak_torque": 900.0}
    records = [_record(0, "eq22", ok, bad), _record(1, "eq22", {**ok, "cost": 3e-3, "peak_torque": 4.0}, bad),
               _record(2, "eq22", ok, {**ok, "peak_torque": 0.4})]  # fmt: skip
    entries = {e.scored_on: e for e in summarise_transfer(records, ("eq22", "mujoco"))}
    assert entries["eq22"].runs == 3 and entries["eq22"].diverged == 0
    assert entries["eq22"].median_cost == pytest.approx(1e-3) and entries["eq22"].median_peak_torque == 2.0
    assert entries["mujoco"].diverged == 2 and entries["mujoco"].divergence_rate == pytest.approx(2 / 3)
    assert entries["mujoco"].median_cost == 35.0 and entries["mujoco"].median_peak_torque == 0.4


def test_the_motor_limit_goes_with_the_gains_to_every_scoring_plant():
    assert transfer.scoring_plant("mujoco", "physical_limited")["torque_limit"] == transfer.MOTOR_LIMIT
    assert "torque_limit" not in transfer.scoring_plant("mujoco", "physical")
    assert transfer.scoring_plant("mujoco_low_friction", "eq22")["model_params"] == {"floor_friction": 0.1}


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--tuned-on", "mujoco"], "--tuned-on: unknown"),
        (["--scored-on", "moon"], "--scored-on: unknown"),
        (["--controllers", "nmpc"], "--controllers: unknown"),
        (["--budget", "0"], "--budget must be >= 1"),
        (["--seeds", "x"], "seed"),
    ],
)
def test_bad_flags_exit_2_with_a_message(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        transfer.parse_args(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


@pytest.mark.slow
def test_quick_writes_the_table_the_report_and_the_paths(tmp_path):
    pytest.importorskip("mujoco")
    out = tmp_path / "t"
    assert transfer.main(["--quick", "--out", str(out), "--no-progress", "--jobs", "1"]) == 0
    lines = (out / "transfer.csv").read_text().splitlines()
    assert lines[0].startswith("controller,task,tuned_on,scored_on")
    assert len(lines) == 1 + 3 * 5  # 3 tuning plants x 5 scoring plants, one controller and task
    report = (out / "report.md").read_text()
    assert "| lqr_fopid | physical_limited |" in report
    assert (out / "paths_s_shape.png").stat().st_size > 10_000
    assert transfer.main(["--quick", "--out", str(out), "--no-progress", "--resume"]) == 0  # all stored: reports


def test_the_auto_design_follows_each_plant_and_leaves_the_default_grid_alone():
    from tuners.experiments.transfer import TransferConfig, design_for, transfer_cells

    assert design_for({}, "auto") is None and design_for({"model": "physical"}, "eq22") is None
    physical = design_for({"model": "physical"}, "auto")
    assert physical["lqr_model"] == "no_slip" and physical["design_period"] == 0.02
    assert physical["wheel_inertia"] == 2.5e-4  # the physical plant's own default wheel
    default = transfer_cells(TransferConfig(seeds=(0,)))
    auto = transfer_cells(TransferConfig(seeds=(0,), lqr_model="auto"))
    assert all("controller_config" not in c.spec.problem for c in default)  # the committed grid's keys stand
    moved = {c.tuned_on for c in auto if "controller_config" in c.spec.problem}
    assert moved == {"physical", "physical_limited"}
