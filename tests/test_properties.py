"""Property-based tests: hostile inputs never crash the env or the objective, never give NaN."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from wmr_gym import make_objective
from wmr_gym.envs import WMRTrackEnv, WMRTrackVectorEnv
from wmr_gym.tasks.trajectories import Segment, SegmentTask

TASK = SegmentTask("tiny", (0.0, 0.0, 0.0), [Segment(0.15, 0.0, 0.6), Segment(0.15, 0.6, 0.6)])
finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
anything = st.floats(allow_nan=True, allow_infinity=True, width=64)
SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(arrays(np.float64, (11,), elements=anything))
def test_env_step_on_any_action(action):
    env = WMRTrackEnv(TASK)
    env.reset(seed=0)
    try:
        _, reward, terminated, _, info = env.step(action)
    except ValueError as exc:
        assert not np.all(np.isfinite(action)), exc
        assert "non-finite" in str(exc)
        return
    assert np.isfinite(reward) and terminated
    assert np.isfinite(info["cost"]) and np.all(np.isfinite(info["gains"]))


@SETTINGS
@given(st.integers(1, 40).flatmap(lambda n: arrays(np.float64, (n, 11), elements=finite)))
def test_vector_env_on_any_finite_actions(actions):
    venv = WMRTrackVectorEnv(num_envs=actions.shape[0], task=TASK)
    venv.reset(seed=1)
    _, rewards, _, _, infos = venv.step(actions)
    assert np.all(np.isfinite(rewards))
    assert np.all(infos["diverged"] == (infos["cost"] > venv.problem.sim.worst_tracking_cost))


def _in_domain(g):
    return np.all((g[:, 3:5] >= 0) & (g[:, 3:5] <= 1)) and np.all(g[:, 5:9] >= 0) and np.all(g[:, 9:] > 0)


OBJ = make_objective(TASK)


@SETTINGS
@given(st.integers(1, 40).flatmap(lambda n: arrays(np.float64, (n, 11), elements=finite)))
def test_objective_on_any_finite_gains(gains):
    try:
        cost = OBJ(gains)
    except ValueError as exc:
        assert not _in_domain(gains), exc
        assert "domain" in str(exc)
        return
    assert cost.shape == (gains.shape[0],)
    assert np.all(np.isfinite(cost)) and np.all(cost >= 0)


@SETTINGS
@given(st.integers(1, 40).flatmap(lambda n: arrays(np.float64, (n, 11), elements=st.floats(-1e6, 1e6))))
def test_objective_on_hostile_gains_inside_the_domain(raw):
    g = raw.copy()
    g[:, 3:5] = np.abs(np.sin(g[:, 3:5]))
    g[:, 5:9] = np.abs(g[:, 5:9])
    g[:, 9:] = np.abs(g[:, 9:]) + 1e-6
    cost = OBJ(g)
    assert np.all(np.isfinite(cost)) and np.all(cost >= 0)
