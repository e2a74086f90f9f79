"""A study that lands in pieces: committed cells read back, resumed from, and never overwritten."""

import gzip
import json
from dataclasses import replace

import pytest

from tuners.experiments import study
from tuners.harness.committed_cells import newest_versions, read_cells, read_cells_file, write_cells
from tuners.harness.rows import LeaderboardRow, tuner_version_of

FLAGS = ["--preset", "quick", "--methods", "igwo,random", "--tasks", "s_shape", "--budgets", "100"]


def _run(tmp_path, name, cells, *extra):
    args, preset = study.parse_args([*FLAGS, "--out", str(tmp_path / name), "--cells", str(cells), "--jobs", "1",
                                     "--no-progress", *extra])  # fmt: skip
    return study.run(args, preset)


def _lines(path):
    with gzip.open(path, "rt") as fh:
        return fh.read().splitlines()


def test_a_fresh_store_resumes_from_committed_cells_and_runs_nothing_twice(tmp_path, capsys):
    cells = tmp_path / "cells"
    assert _run(tmp_path, "first", cells) == 0
    committed = _lines(cells / "s_shape.jsonl.gz")
    assert len(committed) == 6  # 2 methods x 3 seeds
    capsys.readouterr()
    assert _run(tmp_path, "fresh_clone", cells) == 0
    out = capsys.readouterr().out
    assert "imported 6 committed cells" in out and "6 cells (6 already stored)" in out
    assert _lines(cells / "s_shape.jsonl.gz") == committed  # no row changed, none added
    from tuners.harness.store import read_rows

    stored = {r.key: r.to_json() for r in read_rows(tmp_path / "fresh_clone" / study.STORE_NAME)}
    assert sorted(stored.values()) == sorted(committed)


def test_bad_lines_are_named_the_good_rows_kept_and_the_file_left_alone(tmp_path, capsys):
    cells = tmp_path / "cells"
    assert _run(tmp_path, "first", cells) == 0
    good = _lines(cells / "s_shape.jsonl.gz")
    foreign = json.loads(good[0])
    foreign["budget"] = 777  # a cell of another preset
    unknown = json.loads(good[1])
    unknown["tuner"] = "magic"
    bad = [*good[:3], '{"tuner": "igwo", "task"', json.dumps(foreign), json.dumps(unknown)]
    path = cells / "s_shape.jsonl.gz"
    with gzip.open(path, "wt") as fh:
        fh.write("\n".join(bad) + "\n")
    before = path.read_bytes()
    capsys.readouterr()
    assert _run(tmp_path, "second", cells) == 0
    err = capsys.readouterr().err
    assert f"{path}:4: not a result row" in err
    assert f"{path}:5: igwo on s_shape, seed 0, 777 episodes is not a cell of this grid" in err
    assert f"{path}:6: unknown method 'magic'" in err
    assert f"{path} not rewritten" in err
    assert path.read_bytes() == before  # nothing overwritten
    got = read_cells(cells, known_methods=study.METHODS)
    assert len(got.rows) == 4 and len(got.problems) == 2  # the torn line and the unknown method


def test_a_truncated_gzip_keeps_the_lines_before_the_tear(tmp_path):
    from tuners.harness.rows import LeaderboardRow

    rows = [LeaderboardRow("igwo", "s_shape", s, 10, 1.0, 10, 0.1, [0.0], [[10, 1.0]]) for s in range(50)]
    written, _ = write_cells(rows, tmp_path)
    path = tmp_path / "s_shape.jsonl.gz"
    assert written == {"s_shape.jsonl.gz": 50}
    data = path.read_bytes()
    path.write_bytes(data[: len(data) * 2 // 3])
    got = read_cells(tmp_path)
    assert got.problems and "the file is torn" in got.problems[-1] and str(path) in got.problems[-1]
    assert len(got.rows) < 50
    written, left = write_cells(rows, tmp_path)
    assert not written and left and path.read_bytes() == data[: len(data) * 2 // 3]


def test_cells_not_a_folder_exits_2(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(SystemExit) as exc:
        study.parse_args([*FLAGS, "--out", str(tmp_path / "o"), "--cells", str(f)])
    assert exc.value.code == 2


def test_the_committed_cells_of_the_study_read_back_whole():
    """Every committed cells file is clean: each row a cell of the full preset, once, under its problem's file."""
    from pathlib import Path

    folder = Path(__file__).resolve().parents[1] / "docs" / "results" / "study" / "cells"
    files = sorted(folder.glob("*.jsonl.gz"))
    if not files:
        pytest.skip("no committed cells yet")
    valid = {c.key for c in study.study_cells(study.PRESETS["full"])[0]}
    got = read_cells(folder, study.METHODS, valid)
    assert not got.problems, got.problems[:5]
    assert len({r.key for r in got.rows}) == len(got.rows) > 0
    assert not got.stale, f"{len(got.stale)} stale rows (an older method version): re-run them with --resume"
    for path in files:
        assert {r.task for r in read_cells_file(path).rows} == {path.name.removesuffix(".jsonl.gz")}


def test_a_committed_file_keeps_every_number_but_the_evaluation_seconds_to_four_digits(tmp_path):
    """The seconds of each evaluation (half of a file's size at full precision) are kept to four significant
    digits; costs, histories and gains read back bit for bit, and the file is smaller than at full precision."""
    import math

    import numpy as np

    from tuners.harness.committed_cells import SECONDS_DIGITS
    from tuners.harness.rows import LeaderboardRow

    rng = np.random.default_rng(0)
    seconds = np.cumsum(rng.random(3000) * 1e-3).tolist()
    row = LeaderboardRow(
        tuner="igwo", task="s_shape", seed=3, budget=3000, best_cost=1.234567890123e-4, evaluations=3000,
        wall_time=1.0, best_x=rng.random(11).tolist(), history=[[float(i + 1), 1.0 / (i + 1)] for i in range(3000)],
        extra={"history_seconds": seconds},
    )  # fmt: skip
    written, _ = write_cells([row], tmp_path)
    back = read_cells_file(tmp_path / "s_shape.jsonl.gz").rows[0]
    assert back.best_cost == row.best_cost and back.best_x == row.best_x and back.history == row.history
    got = back.extra["history_seconds"]
    assert len(got) == len(seconds) and got != seconds
    assert all(math.isclose(a, b, rel_tol=0.5 * 10 ** (1 - SECONDS_DIGITS)) for a, b in zip(got, seconds, strict=True))
    full = gzip.compress((row.to_json() + "\n").encode(), mtime=0)
    assert (tmp_path / "s_shape.jsonl.gz").stat().st_size < 0.8 * len(full)


def test_a_method_version_makes_old_rows_stale_and_their_re_runs_replace_them(tmp_path, capsys):
    """Rows of an older method version are not cells of today's grid: named stale, run again, and replaced in
    the committed file by their re-runs (random search, re-registered at version 2 for the test)."""
    from tuners import register_tuner
    from tuners.algorithms.reference import RandomSearch

    assert tuner_version_of("gradient") >= 2 and tuner_version_of("random") == 1
    cells = tmp_path / "cells"
    flags = ["--preset", "quick", "--methods", "random", "--tasks", "s_shape", "--budgets", "100", "--seeds", "0"]

    def run(name):
        args, preset = study.parse_args([*flags, "--out", str(tmp_path / name), "--cells", str(cells), "--jobs", "1",
                                         "--no-progress"])  # fmt: skip
        assert study.run(args, preset) == 0

    run("a")
    (old,) = read_cells(cells).rows
    assert old.tuner_version == 1 and old.key.endswith("|v1")

    class RandomV2(RandomSearch):
        version = 2

    register_tuner("random", RandomV2, overwrite=True)
    try:
        valid = {c.key for c in study.study_cells(study.PRESETS["quick"])[0]}
        got = read_cells(cells, study.METHODS, valid)
        assert got.stale == [old] and not got.problems and not got.rows
        capsys.readouterr()
        run("b")
        assert "1 committed cells are stale, run by an older method version (random v1: 1)" in capsys.readouterr().out
        (new,) = read_cells(cells).rows
        assert new.tuner_version == 2 and new.key.endswith("|m2") and new.cell == old.cell
        assert newest_versions([old, new]) == [new]
    finally:
        register_tuner("random", RandomSearch, overwrite=True)


def test_rows_written_before_versions_read_as_version_1():
    row = LeaderboardRow.from_dict(
        {
            "tuner": "gradient",
            "task": "s_shape",
            "seed": 0,
            "budget": 10,
            "best_cost": 1.0,
            "evaluations": 10,
            "wall_time": 0.1,
            "best_x": [0.0],
            "history": [[10, 1.0]],
            "schema": 2,
        }
    )
    assert row.tuner_version == 1 and not row.key.endswith("|m1")
    assert replace(row, tuner_version=2).key.endswith("|m2")


@pytest.mark.parametrize("seeds, message", [("99", "have seeds 0-29 at most"), ("x", "is not an integer"),
                                             ("3-1", "empty range")])  # fmt: skip
def test_study_seeds_are_checked_before_any_work(tmp_path, capsys, seeds, message):
    with pytest.raises(SystemExit) as exc:
        study.parse_args(["--preset", "full", "--seeds", seeds, "--out", str(tmp_path / "o")])
    assert exc.value.code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_study_seeds_narrow_the_grid():
    _, preset = study.parse_args(["--preset", "full", "--methods", "random", "--tasks", "s_shape", "--seeds", "3,29"])
    cells, _ = study.study_cells(preset)
    assert sorted({(c.budget, c.seed) for c in cells}) == [(300, 3), (300, 29), (1000, 3), (1000, 29), (3000, 3),
                                                           (3000, 29), (10000, 3), (30000, 3)]  # fmt: skip
