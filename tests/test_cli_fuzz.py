"""Any argv given to a command line's parser ends in success, exit 0 (--help) or exit 2 with a message.

Hypothesis builds argvs from each CLI's own flags and hostile values (empty, negative, huge,
non-finite, malformed lists, unknown names). The parsers run whole, validation included,
but no experiment starts (``parse_args`` does no work). ``--plugin`` is left out: it
imports what it names, which is its job (its failures are tested in test_faults and
test_leaderboard_and_compare).
"""

from __future__ import annotations

import contextlib
import io
import os
import tempfile

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from baselines import reproduce
from tuners.experiments import bbob, compare, contextual, limits, pareto, robust, transfer

RUN_FLAGS = ["--jobs", "--resume", "--fresh", "--lease", "--store-journal", "--no-progress", "--out", "--help"]
CLIS = {
    "compare": (
        compare.parse_args,
        ["--tuners", "--variant", "--tasks", "--seeds", "--budget", "--population", "--dt", "--export", "--scheduler"],
    ),
    "reproduce": (
        reproduce.parse_args,
        ["--quick", "--seeds", "--budget", "--population", "--tuner", "--dt", "--baselines", "--nmpc-budget"],
    ),
    "bbob": (bbob.parse_args, ["--quick", "--functions", "--dims", "--instances", "--runs", "--budget-factor"]),
    "robust": (
        robust.parse_args,
        ["--quick", "--task", "--scenarios", "--k", "--test-k", "--budget", "--seeds", "--dt", "--tuner", "--out"],
    ),
    "transfer": (
        transfer.parse_args,
        ["--quick", "--controllers", "--tasks", "--tuners", "--seeds", "--budget", "--tuned-on", "--scored-on"],
    ),
    "limits": (
        limits.parse_args,
        ["--quick", "--controllers", "--tasks", "--limits", "--metric", "--settings", "--seeds", "--budget", "--tuner"],
    ),
    "pareto": (
        pareto.parse_args,
        [
            "--quick",
            "--tasks",
            "--controller",
            "--seeds",
            "--nsga-evaluations",
            "--nsga-population",
            "--sweep",
            "--sweep-budget",
            "--tuner",
            "--ref-cost",
            "--ref-torque",
            "--ref-effort",
            "--scheduler",
        ],
    ),
    "contextual": (
        contextual.parse_args,
        ["--quick", "--episodes", "--tasks", "--budgets", "--nominal-budget", "--dt", "--seed", "--context-seed"],
    ),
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
