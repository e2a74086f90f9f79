"""Any argv given to a command line's parser ends in success, exit 0 (--help) or exit 2 with a message.

Hypothesis builds argvs from each CLI's own flags and hostile values (empty, negative, huge,
non-finite, malformed lists, unknown names). The parsers run whole, validation included,
but no experiment starts (``parse_args`` does no work). ``--plugin`` is left out: it
imports what it names, which is its job (its failures are tested in test_faults and
test_leaderboard_and_compare).
"""

from __future__ import annotations

import contextlib
import importlib
import io
import os
import tempfile

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from baselines import reproduce
from tuners.experiments import EXPERIMENTS, bbob
from tuners.experiments import tune as tune_command
from tuners.harness import experiment as driver

RUN_FLAGS = ["--jobs", "--resume", "--fresh", "--lease", "--store-journal", "--no-progress", "--out", "--help"]
#: flags left out of the fuzzing: --plugin imports what it names (module docstring)
UNFUZZED = ("--help", "-h", "--plugin")


def _flags(parser) -> list[str]:
    return sorted({s for a in parser._actions for s in a.option_strings if s not in UNFUZZED and s not in RUN_FLAGS})


def _experiment_cli(experiment):
    return (lambda argv: driver.parse(experiment, argv)), _flags(driver.build_parser(experiment))


def _tune_cli():
    return tune_command.parse_args, _flags(tune_command.build_parser())


#: Every command of the registry (tuners.experiments.EXPERIMENTS), the reproduction and tune, with the flags
#: read off its own parser: a command registered there is fuzzed with no edit here.
CLIS = {
    **{n: _experiment_cli(importlib.import_module(f"tuners.experiments.{n}").EXPERIMENT) for n in EXPERIMENTS},
    "reproduce": _experiment_cli(reproduce.EXPERIMENT),
    "tune": _tune_cli(),
}
VALUES = st.one_of(
    st.sampled_from(["", "0", "-1", "1", "2", "3", "7", "nan", "inf", "-inf", "1e300", "0.5", "1e-9", "99999999999"]),
    st.sampled_from(["0-2", "2-0", "0-", "-", ",", "0,,1", "1-3,5", "a-b", "0-99999999"]),
    st.sampled_from(["igwo", "igwo,igwo", "gwo,nope", "ppo", "de", "cma", "random", "circle", "s_shape,s_shape"]),
    st.sampled_from(["bsc_fopid", "lqr_fopid,nope", "peak_force", "peak_speed", "penalty,saturating", "5,10", "5,-1"]),
    st.sampled_from(
        ["robust", "nominal", "jsonl,csv", "ioh", "parquet", "wal", "delete", "local", "tcp://127.0.0.1:9"]
    ),
    st.sampled_from(["x=igwo", "igwo=gwo", "v=gwo:population=3", "v=nope", "=", "v=igwo:bad"]),
    st.text(alphabet="abc019-_=,.:", max_size=12),
)


def _argv(flags: list[str]) -> st.SearchStrategy[list[str]]:
    """Mostly flag-value pairs, with stray tokens between them."""
    flag = st.sampled_from(flags + RUN_FLAGS)
    pair = st.tuples(flag, VALUES).map(list)
    stray = st.one_of(flag, VALUES).map(lambda t: [t])
    return st.lists(st.one_of(pair, pair, stray), max_size=5).map(lambda parts: [t for p in parts for t in p])


@pytest.mark.parametrize("cli", sorted(CLIS))
def test_any_argv_ends_in_a_result_or_exit_0_or_2(cli):
    parse, flags = CLIS[cli]
    here = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)  # a relative --out lands here; no value starts with "/"
        try:

            @settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
            @given(_argv(flags))
            def check(argv):
                err = io.StringIO()
                with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                    try:
                        parse(argv)
                    except SystemExit as exc:
                        assert exc.code in (0, 2), f"{argv}: exit {exc.code}"
                        if exc.code == 2:
                            assert "error:" in err.getvalue(), f"{argv}: exit 2 without a message"

            check()
        finally:
            os.chdir(here)


def test_a_huge_bbob_run_count_is_refused_at_once():
    """Found by the fuzz test in CI: --runs 99999999999 listed its cells up front and filled 24 GB of memory."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), pytest.raises(SystemExit) as exc:
        bbob.parse_args(["--runs", "99999999999"])
    assert exc.value.code == 2 and "at most 1000" in err.getvalue()
