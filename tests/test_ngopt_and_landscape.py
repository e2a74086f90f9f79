"""NGOpt (its metamodel shim), the Optuna samplers' inferred space, and landscape cards."""

import subprocess
import sys

import numpy as np
import pytest

from tuners import make_tuner
from tuners.analysis.landscape import cluster_costs, landscape_card

ng = pytest.importorskip("nevergrad")


def _quadratic(x):
    return np.sum((x - 0.3) ** 2, axis=1)


def test_ngopt_runs_its_metamodel_at_small_budgets():
    # at 300 evaluations in 11-D with 20 workers NGOpt picks a MetaModel, which calls float() on a 1-element array
    res = make_tuner("ngopt", seed=0).minimize(_quadratic, np.tile([0.0, 1.0], (11, 1)), 300)
    assert res.evaluations == 300 and res.best_cost < 0.05
    assert res.extra["chosen"] == "_MetaModel"


def test_ngopt_shim_is_still_needed():
    """Fails once a Nevergrad release converts the metamodel's prediction itself: then remove the shim."""
    from tuners.algorithms.ngopt import metamodel_float_shim, shim_needed

    if not shim_needed():
        pytest.skip("this numpy converts one-element arrays: the shim is not applied")
    from nevergrad.optimization import metamodel

    with pytest.raises(TypeError, match="only 0-dimensional arrays"):
        with metamodel_float_shim(enabled=False):  # the shim off: upstream's own code
            param = ng.p.Array(shape=(11,), lower=0.0, upper=1.0)
            param.random_state.seed(0)
            opt = ng.optimizers.NGOpt(parametrization=param, budget=300, num_workers=20)
            for _ in range(15):
                cands = [opt.ask() for _ in range(20)]
                for c in cands:
                    opt.tell(c, float(_quadratic(c.value[None])[0]))
    assert "float" not in vars(metamodel)  # nothing is left behind


@pytest.mark.parametrize(
    "cli, flag", [("tuners.experiments.study", "--methods"), ("tuners.experiments.compare", "--tuners")]
)
def test_ngopt_without_nevergrad_exits_2_naming_the_extra(tmp_path, cli, flag):
    code = (
        "import sys; sys.modules['nevergrad'] = None  # as if the hpo extra were not installed\n"
        f"from {cli} import main\n"
        f"main([{flag!r}, 'ngopt', '--out', {str(tmp_path)!r}])\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "hpo" in done.stderr and "ngopt" in done.stderr


def test_igwo_sampler_infers_the_space_from_the_study():
    optuna = pytest.importorskip("optuna")
    from tuners.integrations.optuna import DEFAULT_BUDGET, IGWOSampler

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = IGWOSampler(seed=0)
    study = optuna.create_study(sampler=sampler)
    study.optimize(
        lambda t: (t.suggest_float("x", -2, 2) - 0.5) ** 2 + t.suggest_float("y", 0, 1, log=False), n_trials=120
    )
    assert study.best_value < 0.05
    assert not sampler.done and DEFAULT_BUDGET > 120


def test_a_vertex_optimum_is_labelled_one_basin_on_the_bounds():
    def evaluate(u):
        return np.sum((u - 1.2) ** 2, axis=1) + 1.0, np.zeros(len(u), dtype=bool)

    card = landscape_card("vertex", evaluate, 4, starts=8)
    assert card.label == "one basin, optimum on the bounds" and card.on_bounds == 4
    assert card.share_within == 1.0 and card.diverged_share == 0.0


def test_a_multimodal_function_is_labelled_so():
    def evaluate(u):
        x = 6 * u - 3
        f = np.sum(x**2 - 2.5 * np.cos(2 * np.pi * x), axis=1) + 20.0  # Rastrigin-like, many basins
        return f, f > 60

    card = landscape_card("rastrigin", evaluate, 3, starts=16)
    assert card.label.startswith("multimodal") and len(card.clusters) > 3
    assert sum(n for _, n in card.clusters) == 16


def test_costs_cluster_by_relative_distance():
    assert cluster_costs(np.array([1.0, 1.0005, 2.0, np.inf]), 1e-3) == ((1.0, 2), (2.0, 1))
