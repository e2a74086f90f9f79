"""The noisy twin (as on hardware, two runs of one gain vector differ) and the GP Bayesian optimiser."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import wmr_gym
from tuners import CellSpec, make_tuner, run_cell

ROOT = Path(__file__).resolve().parents[1]
NOISE = {"pose_noise_sd": 1e-3, "velocity_noise_sd": 5e-3, "disturbance_torque": 0.3}
GAINS = np.asarray(wmr_gym.PAPER_GAINS)[None]


def test_the_noisy_twin_differs_between_evaluations_and_repeats_from_its_seed():
    a = wmr_gym.make_objective("circle", noisy=True, plant=NOISE, seed=3)
    b = wmr_gym.make_objective("circle", noisy=True, plant=NOISE, seed=3)
    first, second = a(GAINS)[0], a(GAINS)[0]
    assert first != second  # a second run of the same gains is another draw
    assert (b(GAINS)[0], b(GAINS)[0]) == (first, second)  # the sequence repeats from the seed
    assert wmr_gym.make_objective("circle", noisy=True, plant=NOISE, seed=4)(GAINS)[0] != first
    batch = a(np.repeat(GAINS, 3, axis=0))
    assert len(set(batch.tolist())) == 3  # each run of a batch draws its own noise


def test_the_deterministic_twin_is_the_quiet_robot():
    noisy = wmr_gym.make_objective("circle", noisy=True, plant=NOISE)
    quiet = wmr_gym.make_objective("circle")
    assert noisy.deterministic_twin()(GAINS)[0] == quiet(GAINS)[0]


def test_a_noisy_twin_without_noise_is_refused():
    with pytest.raises(ValueError, match="noisy=True needs a noise level"):
        wmr_gym.make_objective("circle", noisy=True)
    with pytest.raises(ValueError, match="no exact gradient"):
        wmr_gym.make_objective("circle", noisy=True, plant=NOISE).value_and_grad(GAINS)


def test_the_leaderboard_scores_a_noisy_run_on_the_deterministic_twin():
    spec = CellSpec("random", "circle", 0, 20, {"population": 10}, {"noisy": True, "plant": NOISE, "sim": {"dt": 0.1}})
    row = run_cell(spec)
    quiet = wmr_gym.make_objective("circle", sim={"dt": 0.1})
    assert row.best_cost == quiet(np.asarray(row.best_gains)[None])[0]
    assert row.extra["noisy_best_cost"] != row.best_cost


@pytest.mark.slow
def test_bo_beats_random_search_at_a_hardware_budget():
    objective = wmr_gym.make_objective("s_shape", sim={"dt": 0.05})
    bo = make_tuner("bo", seed=0).minimize(objective, objective.bounds, 40)
    rnd = make_tuner("random", seed=0).minimize(objective, objective.bounds, 40)
    assert bo.best_cost < rnd.best_cost
    assert bo.extra["initial_design"] == 23 and bo.extra["proposals"] == 17
    assert 0 < bo.extra["proposal_seconds_mean"] <= bo.extra["proposal_seconds_max"]


def test_bo_below_its_initial_design_runs_the_design_alone():
    tuner = make_tuner("bo", seed=0)
    assert tuner.minimum_budget() == 24
    result = tuner.minimize(lambda x: (x**2).sum(axis=1), np.array([[-1.0, 1.0]] * 3), 5)
    assert result.evaluations == 5 and result.extra["proposals"] == 0


def test_without_botorch_bo_names_its_extra_and_compare_exits_2(tmp_path):
    """A real interpreter in which botorch cannot be imported."""
    script = tmp_path / "no_botorch.py"
    script.write_text(
        "import sys\n"
        "class Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] == 'botorch':\n"
        "            raise ImportError('No module named botorch')\n"
        "sys.meta_path.insert(0, Block())\n"
        "from tuners.experiments import compare\n"
        "compare.parse_args(['--tuners', 'bo', '--out', sys.argv[1]])\n"
    )
    done = subprocess.run([sys.executable, str(script), str(tmp_path / "out")], capture_output=True, text=True,
                          cwd=ROOT, timeout=300)  # fmt: skip
    assert done.returncode == 2
    assert "the bo tuner needs the 'bo' extra" in done.stderr and "Traceback" not in done.stderr
