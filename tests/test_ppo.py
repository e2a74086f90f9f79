import gymnasium as gym
import numpy as np

import wmr_gym
from tuners import make_tuner
from tuners.algorithms.one_step_env import ObjectiveVectorEnv, SB3VecEnvAdapter
from tuners.algorithms.rewards import REWARD_SHAPES, ShapedReward, shape_rewards
from tuners.contract.base import BudgetedObjective, EvaluationBudget
from tuners.contract.conformance import sphere
from wmr_gym.envs import WMRTrackVectorEnv

FAST = {"sim": {"dt": 0.1}}


def test_ppo_uses_wmrtrack_native_vector_env_for_the_robot():
    tuner = make_tuner("ppo", seed=0)
    obj = wmr_gym.make_objective("circle", **FAST)
    f = BudgetedObjective(obj, obj.bounds, EvaluationBudget(10))
    f.target = obj  # what minimize tells the run
    env, key = tuner._vector_env(f, 4)
    assert isinstance(env, WMRTrackVectorEnv) and key == "gains" and env.problem is obj.problem
    g = BudgetedObjective(sphere, np.tile([-1.0, 1.0], (3, 1)), EvaluationBudget(10))
    env, key = tuner._vector_env(g, 4)
    assert isinstance(env, ObjectiveVectorEnv) and key == "x"


def test_objective_env_and_wmrtrack_vector_env_score_actions_alike():
    obj = wmr_gym.make_objective("circle", **FAST)
    actions = np.random.default_rng(0).uniform(-1, 1, (4, 11))
    a = ObjectiveVectorEnv(obj, obj.bounds, 4).step(actions)[4]["cost"]
    venv = WMRTrackVectorEnv(4, problem=obj.problem)
    venv.reset(seed=0)
    b = venv.step(actions)[4]["cost"]
    np.testing.assert_allclose(a, b, rtol=1e-12)


def test_ppo_on_the_robot_stays_in_budget_and_reports_its_policy():
    obj = wmr_gym.make_objective("circle", **FAST)
    res = make_tuner("ppo", seed=1, n_envs=8, n_steps=2).minimize(obj, obj.bounds, 50)
    assert res.evaluations <= 50 and res.extra["rollouts"] == 3  # 3 x 16 episodes + the policy's mean
    assert res.evaluations == 3 * 16 + 1
    x = res.extra["policy_mean_x"]
    assert np.all(x >= obj.bounds[:, 0]) and np.all(x <= obj.bounds[:, 1])
    assert res.extra["policy_mean_cost"] == obj(x[None])[0]
    assert res.best_cost <= res.extra["policy_mean_cost"]


def test_sb3_adapter_trains_ppo_on_gym_make_vec_wmrtrack():
    from stable_baselines3 import PPO

    venv = ShapedReward(gym.make_vec("WMRTrack-v0", num_envs=4, task="circle", **FAST), "log")
    budget = EvaluationBudget(24)
    adapter = SB3VecEnvAdapter(venv, budget, point_key="gains")
    model = PPO("MlpPolicy", adapter, n_steps=2, batch_size=8, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=16)
    assert budget.used == 16 and budget.history[0][0] == 1  # the first evaluation, then every batch's end:
    assert [e for e, _ in budget.history if e % 4 == 0] == [4, 8, 12, 16]
    assert np.isfinite(budget.best_cost)
    adapter.step_async(np.zeros((4, 11)))
    adapter.step_wait()
    adapter.step_async(np.zeros((4, 11)))
    adapter.step_wait()
    adapter.step_async(np.zeros((4, 11)))
    _, rewards, _, _ = adapter.step_wait()  # 24 used: the third batch no longer fits
    assert budget.used == 24 and adapter.exhausted and np.all(rewards == 0)


def test_the_reward_shapes_of_a_batch_of_costs():
    cost = np.array([1e-4, 1e-2, np.nan, 10.0])
    np.testing.assert_allclose(shape_rewards(cost, "rank"), [0.375, 0.125, -0.375, -0.125])
    np.testing.assert_allclose(shape_rewards(cost, "log"), [4.0, 2.0, -2.0, -1.0])  # NaN: lowest minus one
    np.testing.assert_allclose(shape_rewards(cost, "raw"), [-1e-4, -1e-2, -11.0, -10.0])
    assert shape_rewards(np.array([5.0]), "rank").tolist() == [0.0]
    import pytest

    with pytest.raises(ValueError, match="valid: \\['rank', 'raw', 'log'\\]"):
        shape_rewards(cost, "exp")
    with pytest.raises(ValueError, match="reward_shape"):
        make_tuner("ppo", reward_shape="exp")
    assert REWARD_SHAPES == ("rank", "raw", "log")


def test_shaped_reward_wraps_the_vector_env_and_leaves_its_infos():
    base = gym.make_vec("WMRTrack-v0", num_envs=3, task="circle", **FAST)
    actions = np.linspace(-0.5, 0.5, 33).reshape(3, 11)
    base.reset(seed=0)
    _, raw, _, _, infos = base.step(actions)
    np.testing.assert_array_equal(raw, -infos["cost"])  # the env's own reward is -cost
    for shape in REWARD_SHAPES:
        venv = ShapedReward(gym.make_vec("WMRTrack-v0", num_envs=3, task="circle", **FAST), shape)
        venv.reset(seed=0)
        _, rewards, _, _, shaped_infos = venv.step(actions)
        np.testing.assert_array_equal(rewards, shape_rewards(infos["cost"], shape))
        np.testing.assert_array_equal(shaped_infos["cost"], infos["cost"])


def test_the_adapter_without_a_budget_trains_and_records_nothing():
    from stable_baselines3 import PPO

    adapter = SB3VecEnvAdapter(ShapedReward(gym.make_vec("WMRTrack-v0", num_envs=4, task="circle", **FAST), "log"))
    model = PPO("MlpPolicy", adapter, n_steps=2, batch_size=8, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=16)
    assert model.num_timesteps == 16 and not adapter.exhausted


def test_ppo_passes_policy_kwargs_and_callbacks_to_sb3():
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    class Count(BaseCallback):
        calls = 0

        def _on_step(self) -> bool:
            Count.calls += 1
            return True

    tuner = make_tuner(
        "ppo",
        seed=0,
        n_envs=8,
        n_steps=2,
        policy_kwargs={"activation_fn": torch.nn.ReLU},
        callbacks=[Count()],
    )
    result = tuner.minimize(sphere, np.tile([-1.0, 1.0], (3, 1)), 50)
    assert Count.calls > 0 and result.evaluations <= 50
    assert result.options["policy_kwargs"] == {"activation_fn": "torch.nn.modules.activation.ReLU"}
    assert result.options["callbacks"] == ["Count"]
    import pytest

    with pytest.raises(ValueError, match="callbacks"):
        make_tuner("ppo", callbacks=Count())


def test_ppo_writes_a_tensorboard_log_or_says_what_it_needs(tmp_path):
    import importlib.util

    import pytest

    if importlib.util.find_spec("tensorboard") is None:
        with pytest.raises(ValueError, match="pip install tensorboard"):
            make_tuner("ppo", tensorboard_log=str(tmp_path))
        return
    tuner = make_tuner("ppo", seed=0, n_envs=8, n_steps=2, tensorboard_log=str(tmp_path / "tb"))
    tuner.minimize(sphere, np.tile([-1.0, 1.0], (3, 1)), 50)
    assert any((tmp_path / "tb").rglob("events.out.tfevents.*")), "no tensorboard log written"
