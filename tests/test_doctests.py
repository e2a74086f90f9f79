"""The Examples sections of the packages' root functions and classes run, in a child process from the
repository's root (they register controllers, plants and tuners, which must not leak into the other tests)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: module: the names whose docstrings hold Examples
DOCUMENTED = {
    "wmr_gym": ("make_objective", "make_problem", "load_problem", "load_job", "load_tracker", "register_controller",
                "register_plant", "score_run", "judge", "controller_spec", "random_path", "make_scenarios",
                "make_task"),
    "wmr_gym.envs.wmr_track": ("WMRTrackEnv",),
    "tuners": ("make_tuner", "register_tuner", "Tuner", "resolve_tuner"),
}  # fmt: skip

CHILD = """
import doctest, importlib, sys
failed = tried = 0
for module, names in {documented!r}.items():
    mod = importlib.import_module(module)
    for name in names:
        obj = getattr(mod, name)
        finder = doctest.DocTestFinder(recurse=False)
        for test in finder.find(obj, name, globs=dict(vars(importlib.import_module(obj.__module__)))):
            if not test.examples:
                print(f"no examples: {{module}}.{{name}}"); failed += 1
            r = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE).run(test)
            failed += r.failed; tried += r.attempted
print(f"tried {{tried}}, failed {{failed}}")
sys.exit(1 if failed or not tried else 0)
"""


def test_the_root_examples_run():
    done = subprocess.run([sys.executable, "-c", CHILD.format(documented=DOCUMENTED)], cwd=ROOT,
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
