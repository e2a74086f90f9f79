import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wmr_gym.config import RobotParams
from wmr_gym.gains import DEFAULT_GAIN_BOUNDS
from wmr_gym.jit import compiled_available
from wmr_gym.lqr import lqr_gain, lqr_gains
from wmr_gym.model import dynamics_matrices, state_derivative, wheel_speeds
from wmr_gym.plants.paper import Eq22Step


def test_dynamics_matrices_are_eq_22_with_left_wheel_first():
    robot = RobotParams(wheel_radius=0.05, track_width=0.27, mass=4.0, inertia=2.5, friction=0.05)
    a, b = dynamics_matrices(robot)
    np.testing.assert_allclose(np.diag(a), [0, 0, -0.02, -0.02])
    assert np.count_nonzero(a - np.diag(np.diag(a))) == 0
    np.testing.assert_allclose(b[0], [0.25, 0.25, 0, 0])
    np.testing.assert_allclose(b[1], [-0.054, 0.054, 0, 0])
    # x3 = omega_L is driven by tau_L (u3) and loaded by F_L (u1), eq. (18)
    np.testing.assert_allclose(b[2], [-0.02, 0, 0.4, 0])
    np.testing.assert_allclose(b[3], [0, -0.02, 0, 0.4])
    assert np.linalg.matrix_rank(b) == 4


def test_wheel_speeds_realise_the_body_speeds():
    robot = RobotParams()
    w = wheel_speeds(np.array([0.15]), np.array([0.6]), robot)[0]
    r, d = robot.wheel_radius, robot.track_width
    assert r * (w[0] + w[1]) / 2 == pytest.approx(0.15)
    assert r * (w[1] - w[0]) / d == pytest.approx(0.6)


def test_plant_step_matches_solve_ivp_for_held_inputs():
    robot = RobotParams()
    a, b = dynamics_matrices(robot)
    rng = np.random.default_rng(3)
    pose = rng.normal(size=(5, 3))
    x = rng.normal(size=(5, 4)) * 0.3
    u = rng.normal(size=(5, 4))
    h = 0.02
    new_pose, new_x = Eq22Step(np.diag(a), b, h)(pose, x, u)

    def rhs(_t, y):
        y = y.reshape(5, 7)
        dp, dx = state_derivative(y[:, :3], y[:, 3:], u, a, b)
        return np.concatenate([dp, dx], axis=1).ravel()

    sol = solve_ivp(rhs, (0, h), np.concatenate([pose, x], axis=1).ravel(), rtol=1e-12, atol=1e-14, method="DOP853")
    y = sol.y[:, -1].reshape(5, 7)
    np.testing.assert_allclose(new_x, y[:, 3:], rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(new_pose, y[:, :3], atol=1e-7)  # O(h^3) arc approximation


@pytest.mark.parametrize("compiled", [False, True], ids=["numpy-batch", "compiled-newton"])
def test_batched_lqr_equals_control_lqr_over_random_weights(compiled):
    if compiled and not compiled_available():
        pytest.skip("numba unavailable")
    a, b = dynamics_matrices(RobotParams())
    bounds = np.array(DEFAULT_GAIN_BOUNDS)
    rng = np.random.default_rng(7)
    q = rng.uniform(bounds[5:9, 0], bounds[5:9, 1], size=(60, 4))
    rf_rt = rng.uniform(bounds[9:11, 0], bounds[9:11, 1], size=(60, 2))
    r = np.concatenate([rng.uniform(0.1, 20, size=(60, 2)), rf_rt], axis=1)
    k = lqr_gains(a, b, q, r, compiled=compiled)
    for i in range(60):
        oracle = lqr_gain(a, b, np.diag(q[i]), np.diag(r[i]))
        scale = np.abs(oracle).max()
        np.testing.assert_allclose(k[i], oracle, rtol=1e-9, atol=1e-9 * scale)
        assert np.all(np.linalg.eigvals(a - b @ k[i]).real < 0)


def test_lqr_rejects_invalid_weights():
    a, b = dynamics_matrices(RobotParams())
    with pytest.raises(ValueError, match="R weights"):
        lqr_gains(a, b, np.ones((1, 4)), np.zeros((1, 4)))
    with pytest.raises(ValueError, match="Q weights"):
        lqr_gains(a, b, -np.ones((1, 4)), np.ones((1, 4)))
    for bad in (np.nan, np.inf):  # non-finite weights, anywhere in a batch
        q, r = np.ones((3, 4)), np.ones((3, 4))
        q[2, 1] = bad
        with pytest.raises(ValueError, match="Q weights"):
            lqr_gains(a, b, q, np.ones((3, 4)))
        r[1, 3] = bad
        with pytest.raises(ValueError, match="R weights"):
            lqr_gains(a, b, np.ones((3, 4)), r)
    q = np.ones((2, 4))
    q[1, 0] = 0.0  # a zero Q weight is allowed
    assert np.isfinite(lqr_gains(a, b, q, np.ones((2, 4)))).all()


@pytest.mark.parametrize("compiled", [False, True, None])
def test_lqr_marks_unsolvable_rows_as_nan_without_sinking_the_batch(compiled):
    a, b = dynamics_matrices(RobotParams())
    q, r = np.array([[1, 1, 1, 1], [1e300, 1, 1, 1]]), np.array([[1, 1, 1, 1], [1, 1, 1, 1e-300]])
    k = lqr_gains(a, b, q, r, compiled=compiled)
    assert np.all(np.isfinite(k[0])) and np.all(np.isnan(k[1]))


@pytest.mark.parametrize("compiled", [False, True] if compiled_available() else [False])
def test_repeated_weight_rows_get_the_gains_of_their_row_solved_alone(compiled):
    """A robust batch repeats each candidate's (Q, R) for its K scenarios: each distinct row is solved once
    and its gains are those of the row solved alone, bit for bit, wherever it recurs."""
    a, b = dynamics_matrices(RobotParams())
    rng = np.random.default_rng(3)
    q = 10.0 ** rng.uniform(-2, 2, (5, 4))
    r = 10.0 ** rng.uniform(-2, 2, (5, 4))
    order = rng.permutation(np.repeat(np.arange(5), 4))
    k = lqr_gains(a, b, q[order], r[order], compiled=compiled)
    for i, row in enumerate(order):
        np.testing.assert_array_equal(k[i], lqr_gains(a, b, q[row : row + 1], r[row : row + 1], compiled=compiled)[0])
