import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import wmr_gym  # registers WMRTrack-v0
from wmr_gym.envs import WMRTrackEnv, WMRTrackVectorEnv
from wmr_gym.gains import DEFAULT_GAIN_BOUNDS, gains_to_action


def test_gymnasium_check_env_passes_without_warnings():
    env = gym.make("WMRTrack-v0", task="circle")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=True)


def test_sb3_check_env_passes_without_warnings():
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check_env(WMRTrackEnv("circle"), warn=True)


def test_one_step_episode_and_info_contents():
    env = gym.make("WMRTrack-v0")
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    obs2, reward, terminated, truncated, info = env.step(np.zeros(11, dtype=np.float32))
    assert terminated and not truncated
    np.testing.assert_array_equal(obs, obs2)
    assert reward == pytest.approx(-info["cost"])
    assert info["mse"].shape == (3,) and info["gains"].shape == (11,)
    b = np.array(DEFAULT_GAIN_BOUNDS)
    np.testing.assert_allclose(info["gains"], b.mean(axis=1))
    for key in ("diverged", "peak_torque", "peak_force", "peak_speed", "peak_turn_rate", "clipped"):
        assert key in info


def test_same_seed_and_action_give_identical_results(global_rng_guard):
    kwargs = {"task": "circle", "plant": {"pose_noise_sd": 1e-3}}
    action = np.linspace(-0.5, 0.5, 11).astype(np.float32)
    results = []
    for _ in range(2):
        env = gym.make("WMRTrack-v0", **kwargs)
        env.reset(seed=42)
        results.append(env.step(action))
    assert results[0][1] == results[1][1]
    env = gym.make("WMRTrack-v0", **kwargs)
    env.reset(seed=43)
    assert env.step(action)[1] != results[0][1]


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_actions_raise_naming_the_entry(bad):
    env = gym.make("WMRTrack-v0")
    env.reset(seed=0)
    action = np.zeros(11)
    action[3] = bad
    with pytest.raises(ValueError, match=r"\[3\] \(lambda\)"):
        env.step(action)


def test_out_of_range_actions_are_clipped_and_reported(short_task):
    env = WMRTrackEnv(short_task)
    env.reset(seed=0)
    action = np.zeros(11)
    action[0], action[9] = 3.0, -7.0
    _, _, _, _, info = env.step(action)
    assert info["clipped"] == ["kp", "r_force"]
    b = np.array(DEFAULT_GAIN_BOUNDS)
    assert info["gains"][0] == b[0, 1] and info["gains"][9] == b[9, 0]


def test_wrong_action_shape_raises():
    env = WMRTrackEnv("circle")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(10))


def test_bad_options_raise_listing_the_valid_choices():
    with pytest.raises(ValueError, match="available tasks"):
        gym.make("WMRTrack-v0", task="nope")
    with pytest.raises(ValueError, match="valid fields"):
        gym.make("WMRTrack-v0", robot={"mas": 3.0})
    with pytest.raises(TypeError, match="reward_mode"):  # the reward is -cost; shaping is a wrapper's job
        gym.make("WMRTrack-v0", reward_mode="log_cost")
    with pytest.raises(TypeError, match="did you mean 'controller'.*valid: controller, robot"):
        gym.make("WMRTrack-v0", controler="bsc_fopid")
    with pytest.raises(TypeError, match="did you mean 'backend'"):
        wmr_gym.make_objective("circle", backnd="numpy")
    with pytest.raises(ValueError, match="lambda"):
        gym.make("WMRTrack-v0", bounds=np.r_[DEFAULT_GAIN_BOUNDS[:3], [(0, 2.0)], DEFAULT_GAIN_BOUNDS[4:]])


def test_every_gain_at_a_bound_gives_a_finite_bounded_reward(short_task):
    env = WMRTrackEnv(short_task)
    env.reset(seed=0)
    worst = env.problem.sim.worst_tracking_cost
    for action in (np.ones(11), -np.ones(11), np.r_[np.ones(5), -np.ones(6)], np.r_[-np.ones(5), np.ones(6)]):
        _, reward, _, _, info = env.step(action)
        assert np.isfinite(reward) and -2 * worst <= reward < 0
        assert info["diverged"] == (info["cost"] > worst)


def test_a_log_cost_reward_is_a_gymnasium_wrapper():
    env = gym.wrappers.TransformReward(WMRTrackEnv("circle"), lambda r: -np.log10(-r))
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.zeros(11))
    assert reward == pytest.approx(-np.log10(info["cost"]))


def test_render_shows_the_last_episode():
    env = gym.make("WMRTrack-v0", task="circle", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.zeros(11))
    img = env.render()
    assert img.shape == (480, 480, 3) and img.dtype == np.uint8
    assert img.std() > 10  # not a blank frame
    # red pixels of the robot's path and blue ones of the reference
    assert np.any((img[..., 0] > 200) & (img[..., 1] < 80))
    assert np.any((img[..., 2] > 150) & (img[..., 0] < 80))


def test_make_vec_returns_the_native_vector_env_equal_to_single_envs():
    venv = gym.make_vec("WMRTrack-v0", num_envs=5, task="circle", plant={"pose_noise_sd": 5e-4})
    assert isinstance(venv.unwrapped, WMRTrackVectorEnv)
    venv.reset(seed=10)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (5, 11)).astype(np.float32)
    obs, rewards, terminated, truncated, infos = venv.step(actions)
    assert terminated.all() and not truncated.any()
    assert obs.shape == (5, 6) and infos["mse"].shape == (5, 3)
    for i in range(5):
        env = gym.make("WMRTrack-v0", task="circle", plant={"pose_noise_sd": 5e-4})
        env.reset(seed=10 + i)
        _, r, _, _, info = env.step(actions[i])
        assert abs(r - rewards[i]) <= 1e-12 * max(1.0, abs(r))
        np.testing.assert_allclose(info["mse"], infos["mse"][i], rtol=1e-12, atol=1e-15)


def test_vector_env_rejects_bad_actions():
    venv = gym.make_vec("WMRTrack-v0", num_envs=2, task="circle")
    venv.reset(seed=0)
    actions = np.zeros((2, 11))
    actions[1, 10] = np.nan
    with pytest.raises(ValueError, match=r"\[1, 10\] \(r_torque\)"):
        venv.step(actions)


def test_paper_gains_through_the_env_match_the_controller_api():
    # the paper's R is not symmetric, so its 11-dim version averages the pairs
    g = wmr_gym.PAPER_GAINS
    b = np.array(DEFAULT_GAIN_BOUNDS)
    env = WMRTrackEnv("s_shape")
    env.reset(seed=0)
    _, _, _, _, info = env.step(gains_to_action(g, b))
    np.testing.assert_allclose(info["gains"], g, rtol=1e-12)
    assert not info["diverged"] and info["cost"] < 2e-3
