"""The one experiment driver: every experiment plugs into it, and it stores, resumes and reports the same way."""

import argparse
import importlib
import json

import numpy as np
import pytest

from tuners import make_tuner
from tuners.contract.conformance import sphere
from tuners.experiments import EXPERIMENTS  # noqa: E402
from tuners.harness import experiment as driver
from tuners.harness.cells import CellSpec
from tuners.harness.experiment import Experiment, Finished
from tuners.harness.rows import cell_key, make_row
from tuners.harness.store import read_rows

RUN_FLAGS = ("--out", "--jobs", "--resume", "--fresh", "--lease", "--store-journal", "--no-progress")


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_every_experiment_is_one_of_the_driver_and_has_the_run_flags(name):
    module = importlib.import_module(f"tuners.experiments.{name}")
    experiment = module.EXPERIMENT
    assert isinstance(experiment, Experiment)
    assert module.STORE_NAME == experiment.store_name and experiment.store_name.endswith(".sqlite")
    flags = {s for a in driver.build_parser(experiment)._actions for s in a.option_strings}
    assert set(RUN_FLAGS) <= flags, sorted(set(RUN_FLAGS) - flags)


class ToyCell:
    def __init__(self, seed: int, budget: int = 30, fail: bool = False) -> None:
        self.seed, self.budget, self.fail = seed, budget, fail
        self.tuner, self.task = "random", "sphere"

    @property
    def key(self) -> str:
        return cell_key("random", "sphere", self.seed, self.budget, {"fail": self.fail})


def run_toy_cell(cell: ToyCell, progress=None):
    if cell.fail:
        raise RuntimeError("this cell fails on purpose")
    bounds = np.tile([-1.0, 1.0], (3, 1))
    result = make_tuner("random", seed=cell.seed).minimize(sphere, bounds, cell.budget)
    return make_row(result, tuner="random", task="sphere", seed=cell.seed, options={"fail": cell.fail})


class Toy(Experiment):
    prog, description, store_name, default_out = "toy", "A toy experiment.", "toy.sqlite", "runs/toy"
    dask, compiles = False, False
    runner = staticmethod(run_toy_cell)

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--seeds", type=int, default=3)
        parser.add_argument("--fail-seed", type=int, default=-1)

    def configure(self, parser, args):
        if args.seeds < 1:
            parser.error(f"--seeds must be >= 1, got {args.seeds}")
        return args.seeds

    def cells(self, args, plan):
        return [ToyCell(s, fail=s == args.fail_seed) for s in range(plan)]

    def report(self, args, plan, cells, finished: Finished) -> None:
        mine = sorted((finished.rows[c.key] for c in cells if c.key in finished.rows), key=lambda r: r.seed)
        summary = {"seeds": [r.seed for r in mine], "best": [r.best_cost for r in mine], "ran": finished.run.ran}
        (finished.out / "toy.json").write_text(json.dumps(summary))


def _run(tmp_path, *flags) -> int:
    return driver.main(Toy(), ["--out", str(tmp_path), "--jobs", "1", "--no-progress", *flags])


def test_the_driver_runs_stores_and_reports(tmp_path):
    assert _run(tmp_path) == 0
    summary = json.loads((tmp_path / "toy.json").read_text())
    assert summary["seeds"] == [0, 1, 2] and summary["ran"] == 3
    assert len(read_rows(tmp_path / "toy.sqlite")) == 3
    direct = run_toy_cell(ToyCell(1))
    assert summary["best"][1] == direct.best_cost  # the stored row is the cell's own result


def test_the_driver_refuses_a_full_store_without_resume_and_resumes_with_it(tmp_path, capsys):
    assert _run(tmp_path, "--seeds", "2") == 0
    assert _run(tmp_path, "--seeds", "3") == 2
    assert "--resume" in capsys.readouterr().err
    assert _run(tmp_path, "--seeds", "3", "--resume") == 0
    summary = json.loads((tmp_path / "toy.json").read_text())
    assert summary["ran"] == 1 and summary["seeds"] == [0, 1, 2]  # only the new seed ran
    assert _run(tmp_path, "--seeds", "1", "--fresh") == 0
    assert len(read_rows(tmp_path / "toy.sqlite")) == 1


def test_a_failing_cell_exits_1_and_the_rest_are_reported(tmp_path, capsys):
    assert _run(tmp_path, "--fail-seed", "1") == 1
    assert "this cell fails on purpose" in capsys.readouterr().err
    assert json.loads((tmp_path / "toy.json").read_text())["seeds"] == [0, 2]


def test_bad_flags_exit_2_before_any_work(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        _run(tmp_path, "--seeds", "0")
    assert exc.value.code == 2 and "--seeds must be >= 1" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        _run(tmp_path, "--jobs", "0")
    assert exc.value.code == 2
    assert not (tmp_path / "toy.sqlite").exists()


def test_compare_cells_are_the_plan_of_its_flags(tmp_path):
    from tuners.experiments import compare

    args, plan = driver.parse(compare.EXPERIMENT, ["--tuners", "igwo,pso", "--seeds", "0-1", "--out", str(tmp_path)])
    cells = compare.EXPERIMENT.cells(args, plan)
    assert all(isinstance(c, CellSpec) for c in cells) and len(cells) == 4
    assert {(c.tuner, c.seed) for c in cells} == {("igwo", 0), ("igwo", 1), ("pso", 0), ("pso", 1)}


def test_a_checkout_is_dirty_for_changed_code_not_for_changed_results(tmp_path):
    import shutil
    import subprocess

    from tuners.harness.provenance import RESULTS, checkout_state

    if shutil.which("git") is None:
        pytest.skip("no git")
    assert checkout_state(tmp_path) == (None, None)  # not a checkout

    def git(*args):
        return subprocess.run(["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t", *args],
                              capture_output=True, text=True, check=True).stdout.strip()  # fmt: skip

    cells = tmp_path / RESULTS / "study" / "cells" / "s_shape.jsonl"
    cells.parent.mkdir(parents=True)
    cells.write_text("{}\n")
    (tmp_path / "code.py").write_text("x = 1\n")
    git("init", "-q")
    git("add", ".")
    git("commit", "-q", "-m", "first")
    head = git("rev-parse", "HEAD")
    assert checkout_state(tmp_path) == (head, False)
    cells.write_text("{}\n{}\n")  # a grid writes its cells as it goes: still the committed code
    (tmp_path / "new.py").write_text("untracked\n")  # untracked files do not count either
    assert checkout_state(tmp_path) == (head, False)
    (tmp_path / "code.py").write_text("x = 2\n")
    assert checkout_state(tmp_path) == (head, True)


def test_a_row_records_the_checkouts_git_revision():
    import subprocess
    from pathlib import Path

    from tuners.harness.provenance import provenance

    root = Path(__file__).resolve().parents[1]
    head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True)
    if head.returncode != 0:
        pytest.skip("not a git checkout")
    assert provenance()["git_revision"] == head.stdout.strip()


def test_the_driver_writes_where_the_rows_came_from_beside_the_report(tmp_path):
    assert _run(tmp_path, "--seeds", "2") == 0
    page = (tmp_path / "provenance.md").read_text()
    assert f"toy --out {tmp_path} --jobs 1 --no-progress --seeds 2" in page  # the command that wrote it
    assert "2 rows, finished from" in page
    assert "| unknown | 2 |" in page  # the toy's rows record no provenance, and the page says so
    assert _run(tmp_path, "--seeds", "3", "--resume") == 0
    assert "3 rows, finished from" in (tmp_path / "provenance.md").read_text()  # the whole store, not the last run


def test_the_provenance_page_counts_rows_per_revision_machine_and_software():
    from tuners.harness.provenance import provenance
    from tuners.harness.provenance_page import provenance_page

    here = provenance()
    there = {**here, "git_revision": "0123456789abcdef", "git_dirty": True,
             "machine": {**here["machine"], "cpu_model": "Other CPU", "cpus": 64, "cpu_flags": ["avx2"]}}  # fmt: skip
    bounds = np.tile([-1.0, 1.0], (3, 1))
    result = make_tuner("random", seed=0).minimize(sphere, bounds, 5)
    rows = [make_row(result, tuner="random", task="sphere", seed=s, options={}, provenance=p)
            for s, p in enumerate([here, here, there])]  # fmt: skip
    page = provenance_page(rows, "python -m tuners.compare --seeds 0-2")
    assert "| 0123456789+dirty | 1 |" in page
    assert "| Other CPU, 64 CPUs (numeric flags avx2) | 1 |" in page
    if here["git_revision"]:
        assert f"| {here['git_revision'][:10]}{'+dirty' if here['git_dirty'] else ''} | 2 |" in page
    assert "python -m tuners.compare --seeds 0-2" in page
