import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import wmr_gym
from wmr_gym.envs import WMRTrackEnv, WMRTrackVectorEnv
from wmr_gym.objective import make_robust_objective
from wmr_gym.tasks.contexts import ContextDistribution
from wmr_gym.tasks.scenarios import SCENARIO_PRESETS, ScenarioDistribution, make_scenarios

FAST = {"sim": {"dt": 0.05}}


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("mass_factor", (-0.5, 1.0)),
        ("inertia_factor", (0.0, 1.0)),
        ("pose_noise_sd", (-1e-3, 0.0)),
        ("velocity_noise_sd", (0.0, -1.0)),
        ("friction_factor", (2.0, 1.0)),
        ("torque_limit", (0.0, 5.0)),
    ],
)
def test_out_of_range_scenario_options_raise(field, value):
    with pytest.raises(ValueError, match=field):
        ScenarioDistribution(**{field: value})


def test_unknown_preset_and_field_list_the_valid_ones():
    with pytest.raises(ValueError, match="presets: .*robust"):
        make_scenarios("windy")
    with pytest.raises(ValueError, match="valid fields"):
        make_scenarios({"mass": (1, 2)})


def test_sampling_is_deterministic_per_seed_and_stays_in_range():
    dist = SCENARIO_PRESETS["robust"]
    a = [dist.sample(np.random.default_rng(7)) for _ in range(3)]
    b = [dist.sample(np.random.default_rng(7)) for _ in range(3)]
    assert a == b
    draws = [dist.sample(rng) for rng in [np.random.default_rng(0)] for _ in range(200)]
    masses = np.array([d.plant.mass_factor for d in draws])
    assert 0.8 <= masses.min() and masses.max() <= 1.5 and masses.std() > 0.1
    assert all(d.plant.torque_limit == 60.0 for d in draws)
    assert all(abs(d.initial_offset[0]) <= 0.02 and abs(d.initial_offset[2]) <= 0.05 for d in draws)
    assert len({d.noise_seed for d in draws}) == 200


def test_scenarios_change_the_plant(short_task):
    from wmr_gym import HybridController, simulate

    g = np.array(wmr_gym.DEFAULT_GAIN_BOUNDS).mean(axis=1)[None]
    sc = SCENARIO_PRESETS["robust"].sample(np.random.default_rng(1))
    base = simulate(HybridController.from_gains(g), short_task)
    varied = simulate(
        HybridController.from_gains(g),
        short_task,
        plant=sc.plant,
        seeds=[sc.noise_seed],
        initial_offset=sc.initial_offset,
        record=True,
    )
    assert varied.cost[0] != base.cost[0]
    assert varied.peak_torque[0] <= 60.0 + 0.5 + 1e-9  # the limit plus the disturbance
    np.testing.assert_allclose(varied.traces.pose[0, 0], short_task.start_pose + np.array(sc.initial_offset))


def test_robust_objective_with_one_nominal_scenario_equals_the_nominal_objective():
    nominal = wmr_gym.make_objective("circle", **FAST)
    robust = make_robust_objective("circle", scenarios="nominal", k=1, **FAST)
    g = np.random.default_rng(0).uniform(nominal.bounds[:, 0], nominal.bounds[:, 1], (5, 11))
    np.testing.assert_array_equal(robust(g), nominal(g))


def test_robust_objective_uses_common_random_numbers_and_cvar_is_the_tail():
    mean = make_robust_objective("circle", k=6, seed=3, **FAST)
    cvar = make_robust_objective("circle", k=6, seed=3, risk="cvar", alpha=0.34, **FAST)
    g = np.random.default_rng(1).uniform(mean.bounds[:, 0], mean.bounds[:, 1], (4, 11))
    costs = mean.scenario_costs(g)
    assert costs.shape == (4, 6)
    # the same scenarios for every candidate, alone or batched (BLAS may differ in the last bits)
    np.testing.assert_allclose(mean.scenario_costs(g[2:3]), costs[2:3], rtol=1e-12)
    np.testing.assert_allclose(mean(g), costs.mean(axis=1))
    np.testing.assert_allclose(cvar(g), np.sort(costs, axis=1)[:, -3:].mean(axis=1))
    assert np.all(cvar(g) >= mean(g))
    with pytest.raises(ValueError, match="risk"):
        make_robust_objective("circle", risk="max")


def test_env_with_scenarios_is_deterministic_and_matches_its_vector_env(global_rng_guard):
    kwargs = {"task": "circle", "scenarios": "robust", **FAST}
    actions = np.random.default_rng(2).uniform(-1, 1, (3, 11))
    venv = WMRTrackVectorEnv(3, **kwargs)
    venv.reset(seed=5)
    rewards = venv.step(actions)[1]
    for i in range(3):
        env = WMRTrackEnv(**kwargs)
        env.reset(seed=5 + i)
        r = env.step(actions[i])[1]
        assert abs(r - rewards[i]) <= 1e-12 * abs(r)
    env = WMRTrackEnv(**kwargs)
    env.reset(seed=6)
    assert env.step(actions[0])[1] != rewards[0]


def test_contextual_env_passes_the_checkers():
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make("WMRTrack-v0", contexts=True, **FAST).unwrapped, skip_render_check=True)
        sb3_check_env(WMRTrackEnv(contexts=True, **FAST), warn=True)


def test_contextual_env_observes_its_context_and_splits_train_from_test():
    dist = ContextDistribution()
    assert not set(dist.split("train")) & set(dist.split("test"))
    assert len(dist.split("train")) + len(dist.split("test")) == dist.pool_size
    env = WMRTrackEnv(contexts=dist, split="test", render_mode="rgb_array", **FAST)
    seen = set()
    for seed in range(6):
        obs, info = env.reset(seed=seed)
        ctx = info["context"]
        assert ctx in dist.split("test")
        np.testing.assert_allclose(obs, ctx.features())
        seen.add(ctx)
    assert len(seen) > 1
    _, reward, _, _, info = env.step(np.zeros(11))
    assert np.isfinite(reward) and info["context"] == ctx
    assert env.render().shape == (480, 480, 3)


def test_contextual_vector_env_equals_single_envs_and_resamples_contexts():
    venv = WMRTrackVectorEnv(4, contexts=True, **FAST)
    obs0, _ = venv.reset(seed=11)
    actions = np.random.default_rng(3).uniform(-1, 1, (4, 11))
    obs1, rewards, _, _, infos = venv.step(actions)
    assert not np.array_equal(obs0, obs1)  # same-step autoreset drew new contexts
    for i in range(4):
        env = WMRTrackEnv(contexts=True, **FAST)
        obs, info = env.reset(seed=11 + i)
        np.testing.assert_array_equal(obs, obs0[i])
        r = env.step(actions[i])[1]
        assert abs(r - rewards[i]) <= 1e-12 * abs(r)
        assert infos["context"][i] == info["context"]
