"""Ask/tell runs stopped in one process and finished in another end as uninterrupted runs."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from tuners import available_tuners, make_tuner
from tuners.contract.conformance import sphere

BOUNDS = np.tile([-5.0, 5.0], (4, 1))
BUDGET = 150
#: The model-based tuners fit a GP at every ask (seconds each at 150 points): the same replay on a shorter run.
MODEL_BASED = ("auto", "bo", "turbo")
MODEL_BASED_BUDGET = 40

FINISH = """
import json, sys
import numpy as np
from tuners import make_tuner
from tuners.contract.conformance import sphere
out = {}
for name, state in json.load(open(sys.argv[1])).items():
    tuner = make_tuner(name, seed=7)
    tuner.load_state_dict(state)
    while not tuner.done:
        x = tuner.ask()
        tuner.tell(x, sphere(x))
    r = tuner.result()
    out[name] = [r.best_x.tolist(), r.best_cost, r.evaluations, r.history.tolist()]
json.dump(out, open(sys.argv[2], "w"))
"""


@pytest.mark.slow
@pytest.mark.parametrize("model_based", [False, True], ids=["cheap", "model_based"])
def test_a_checkpoint_restored_in_a_new_process_ends_bit_identical(tmp_path, model_based):
    names = [n for n in available_tuners() if (n in MODEL_BASED) == model_based]
    budget = MODEL_BASED_BUDGET if model_based else BUDGET
    states, reference = {}, {}
    for name in names:
        r = make_tuner(name, seed=7).minimize(sphere, BOUNDS, budget)
        reference[name] = [r.best_x.tolist(), r.best_cost, r.evaluations, r.history.tolist()]
        tuner = make_tuner(name, seed=7)
        tuner.start(BOUNDS, budget)
        for _ in range(2):  # stop after two tells
            x = tuner.ask()
            tuner.tell(x, sphere(x))
        states[name] = tuner.state_dict()
        tuner.close()
    (tmp_path / "states.json").write_text(json.dumps(states))
    subprocess.run(
        [sys.executable, "-c", FINISH, str(tmp_path / "states.json"), str(tmp_path / "out.json")], check=True
    )
    finished = json.loads((tmp_path / "out.json").read_text())
    assert sorted(finished) == sorted(names)
    for name in names:
        assert finished[name] == json.loads(json.dumps(reference[name])), name


def test_a_checkpoint_of_code_that_asks_differently_is_refused():
    tuner = make_tuner("gwo", seed=0)
    tuner.start(BOUNDS, 60)
    x = tuner.ask()
    tuner.tell(x, sphere(x))
    state = tuner.state_dict()
    state["told"][0]["x"][0][0] += 1e-9  # as if another version had asked this
    with pytest.raises(ValueError, match="does not replay"):
        make_tuner("gwo", seed=0).load_state_dict(state)
    with pytest.raises(ValueError, match="options differ"):
        make_tuner("gwo", seed=1).load_state_dict(tuner.state_dict())
