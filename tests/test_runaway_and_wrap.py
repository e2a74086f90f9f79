"""A robot that spins: the runaway rule flags it, and the gradient's value is the cost even past 2 pi.

The point is the one an independent check found: ``kanayama_lqr`` on the physical plant, the S-shape,
gains near three lower bounds. Without the runaway rule its run stays within 2 m of the path and
under the input bound while the robot spins (tens of rad/s, the heading far past 2 pi).
"""

import numpy as np
import pytest

from wmr_gym import PAPER_GAINS, SimConfig, available_tasks, make_objective

SPINNING = np.array(
    [
        [
            0.346080275,
            387.595597,
            0.00896867838,
            14.4149518,
            1.24176231,
            0.334501237,
            0.100475453,
            0.104427676,
            8.70898566,
        ]
    ]  # fmt: skip
)


def spinning_objective(runaway: bool):
    return make_objective("s_shape", controller="kanayama_lqr", plant="physical", sim={"runaway": runaway})


def test_without_the_rule_the_robot_spins_unflagged_and_the_gradient_value_is_the_cost_bit_for_bit():
    obj = spinning_objective(runaway=False)
    run = obj.evaluate(SPINNING, record=True)
    heading = run.traces.pose[0, :, 2]
    assert not run.diverged[0]
    assert np.abs(heading).max() > 4 * np.pi, "the case needs a heading wrapped far past 2 pi"
    assert run.peak_turn_rate[0] > 50.0
    value, _ = obj.value_and_grad(SPINNING)
    assert value[0] == obj(SPINNING)[0]  # the twins wrap angles as the float loop does (y % 2 pi)


def test_the_runaway_rule_flags_the_spinning_run_and_zeroes_its_gradient():
    obj = spinning_objective(runaway=True)
    run = obj.evaluate(SPINNING)
    assert run.diverged[0] and run.diverge_time[0] < 1.0
    info = obj.grad_info(SPINNING)
    assert info.diverged[0] and np.all(info.grad[0] == 0.0)
    assert info.cost[0] == run.cost[0] == obj(SPINNING)[0]
    assert run.cost[0] > obj.problem.sim.worst_tracking_cost  # worse than any run that did not diverge


def test_the_numpy_loop_applies_the_same_rule():
    compiled = spinning_objective(runaway=True).evaluate(SPINNING)
    numpy = make_objective(
        "s_shape", controller="kanayama_lqr", plant="physical", backend="numpy", sim={"runaway": True}
    ).evaluate(SPINNING)
    assert numpy.diverged[0] and numpy.diverge_time[0] == compiled.diverge_time[0]


@pytest.mark.parametrize("task", available_tasks())
def test_the_rule_flags_no_healthy_run(task):
    """The paper's gains and 64 random gains of the paper's box on the paper's plant, every task: the rule changes
    no cost (the committed study's tuned points are replayed under it in tests/test_golden.py)."""
    on = make_objective(task)
    off = make_objective(task, sim={"runaway": False})
    x = np.vstack([np.asarray(PAPER_GAINS)[None], on.space.from_unit(np.random.default_rng(3).random((64, 11)))])
    assert (~off.evaluate(x).diverged).sum() >= 60
    np.testing.assert_array_equal(on(x), off(x))


def test_a_start_up_chatter_a_hundred_times_the_reference_speed_is_a_divergence():
    """On the physical plant a stiff loop can swing the body at +-15 m/s for a few samples (a 0.15 m/s circle)
    and settle: no robot does that, so the rule ends the run there."""
    x = make_objective("circle").space.from_unit(np.random.default_rng(3).random((64, 11)))[25:26]
    off = make_objective("circle", plant="physical", sim={"runaway": False}).evaluate(x)
    on = make_objective("circle", plant="physical").evaluate(x)
    assert not off.diverged[0] and off.peak_speed[0] > 10.0
    assert on.diverged[0] and on.diverge_time[0] <= 0.1


def test_the_bounds_follow_the_reference_and_can_be_turned_off():
    refs = np.zeros((2, 5, 5))
    refs[0, :, 3], refs[0, :, 4] = 0.2, -0.5
    refs[1, 2, 3] = -1.0
    bounds = SimConfig().runaway_bounds(refs)
    np.testing.assert_allclose(bounds, [[10 * 0.2 + 1.0, 10 * 0.5 + 2 * np.pi], [10 * 1.0 + 1.0, 2 * np.pi]])
    assert np.all(np.isinf(SimConfig(runaway=False).runaway_bounds(refs)))
    with pytest.raises(ValueError, match="runaway_ratio"):
        SimConfig(runaway_ratio=0.0)
    with pytest.raises(ValueError, match="runaway must be True or False"):
        SimConfig(runaway="yes")
