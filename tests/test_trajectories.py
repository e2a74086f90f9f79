import math

import numpy as np
import pytest

import wmr_gym
from wmr_gym.tasks.trajectories import S_SHAPE_TABLE, Segment, SegmentTask, make_task


def test_registry_lists_the_built_in_tasks():
    assert {"s_shape", "circle", "figure8"} <= set(wmr_gym.available_tasks())


def test_unknown_task_lists_the_valid_ones():
    with pytest.raises(ValueError, match="available tasks: .*s_shape"):
        make_task("spiral")


def test_s_shape_hits_every_segment_end_of_the_design_table():
    task = make_task("s_shape")
    ends = task.end_poses
    for i, (_kind, start, end) in enumerate(S_SHAPE_TABLE):
        np.testing.assert_allclose(task._starts[i], start, atol=1e-12)
        np.testing.assert_allclose(ends[i, :2], end, atol=1e-12)
    # each segment starts where the previous ended, and the reference passes there
    ref = task.reference(np.concatenate([task._t0, [task.duration]]))
    np.testing.assert_allclose(ref[1:, :2], ends[:, :2], atol=1e-12)


def test_s_shape_speeds_and_duration():
    task = make_task("s_shape")
    t = np.linspace(0, task.duration, 5000)
    ref = task.reference(t)
    np.testing.assert_allclose(ref[:, 3], 0.15)
    assert set(np.round(np.unique(ref[:, 4]), 12)) == {-0.6, 0.0, 0.6}
    assert task.duration == pytest.approx(13.6666667 + 4 * (math.pi / 2) / 0.6, rel=1e-6)
    np.testing.assert_allclose(task.start_pose, [0, 0, 0])


def test_circle_is_one_closed_lap():
    task = make_task("circle")
    assert task.duration == pytest.approx(2 * math.pi / 0.3)
    t = np.linspace(0, task.duration, 1000)
    ref = task.reference(t)
    np.testing.assert_allclose(np.hypot(ref[:, 0], ref[:, 1]), 0.5, atol=1e-12)
    np.testing.assert_allclose(ref[-1, :2], [0.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(task.start_pose, [0.5, 0.0, math.pi / 2])


def test_figure8_matches_its_formula_and_derivatives():
    task = make_task("figure8")
    t = np.linspace(0, 40, 4001)
    ref = task.reference(t)
    np.testing.assert_allclose(ref[:, 0], np.sin(2 * np.pi * t / 40), atol=1e-12)
    np.testing.assert_allclose(ref[:, 1], 0.5 * np.sin(4 * np.pi * t / 40), atol=1e-12)
    # |p'|^2 = (pi/20)^2 (cos^2 u + cos^2 2u): min at cos^2 u = 3/8, max at u = 0.
    # (docs/design.md#reference-trajectories says 0.16 to 0.22 m/s; the formula gives 0.104 to 0.222.)
    assert ref[:, 3].min() == pytest.approx(math.pi / 20 * math.sqrt(7 / 16), rel=1e-5)
    assert ref[:, 3].max() == pytest.approx(math.pi / 20 * math.sqrt(2), rel=1e-9)
    # omega_d is the derivative of the (unwrapped) heading
    dtheta = np.gradient(np.unwrap(ref[:, 2]), t)
    np.testing.assert_allclose(dtheta[5:-5], ref[5:-5, 4], atol=1e-4)
    # v_d is the speed along the path
    speed = np.hypot(np.gradient(ref[:, 0], t), np.gradient(ref[:, 1], t))
    np.testing.assert_allclose(speed[5:-5], ref[5:-5, 3], atol=1e-5)


def test_reference_is_vectorised_over_any_shape():
    task = make_task("s_shape")
    assert task.reference(np.zeros((2, 3))).shape == (2, 3, 5)
    assert task.reference(np.float64(1.0)).shape == (5,)


def test_segment_task_is_exact_for_a_straight_line_and_an_arc():
    task = SegmentTask("t", (1.0, 2.0, 0.5), [Segment(0.2, 0.0, 2.0), Segment(0.2, 0.4, 3.0)])
    np.testing.assert_allclose(task.end_poses[0], [1 + 0.4 * math.cos(0.5), 2 + 0.4 * math.sin(0.5), 0.5])
    # arc of radius 0.5 about its centre
    c = task.end_poses[0][:2] + 0.5 * np.array([-math.sin(0.5), math.cos(0.5)])
    ref = task.reference(np.linspace(2.0, 5.0, 50))
    np.testing.assert_allclose(np.hypot(ref[:, 0] - c[0], ref[:, 1] - c[1]), 0.5, atol=1e-12)


def test_user_tasks_can_be_registered_and_not_overwritten_by_accident():
    name = "test_line_task"
    wmr_gym.register_task(name, lambda: SegmentTask(name, (0, 0, 0), [Segment(0.1, 0.0, 1.0)]), overwrite=True)
    assert make_task(name).duration == 1.0
    with pytest.raises(ValueError, match="already registered"):
        wmr_gym.register_task(name, lambda: None)
