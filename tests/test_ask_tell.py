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
def test_a_checkpoint_restored_in_a_new_process_ends_bit_identical(tmp_path):
    states, reference = {}, {}
    for name in available_tuners():
        r = make_tuner(name, seed=7).minimize(sphere, BOUNDS, BUDGET)
        reference[name] = [r.best_x.tolist(), r.best_cost, r.evaluations, r.history.tolist()]
        tuner = make_tuner(name, seed=7)
        tuner.start(BOUNDS, BUDGET)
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
    for name in available_tuners():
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
