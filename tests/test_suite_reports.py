"""The test suite says what it did not check: a run without numba names the skipped equivalence tests."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_a_run_without_numba_names_the_skipped_backend_equivalence_tests(tmp_path):
    (tmp_path / "numba.py").write_text("raise ImportError('numba blocked for this test')\n")
    env = {"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}
    cmd = [sys.executable, "-m", "pytest", "-q", "-n", "0", "-p", "no:cacheprovider", "tests/test_compiled.py"]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300, env=env)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    assert "backend-equivalence tests did not run: the compiled backend is unavailable" in out.stdout
    assert " passed" not in out.stdout.splitlines()[-1]  # every one of them skipped, none silently passed


@pytest.mark.slow
def test_the_default_backend_numpy_still_runs_the_equivalence_tests():
    env = {"WMRTRACK_BACKEND": "numpy", "PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/root")}
    out = subprocess.run([sys.executable, "-m", "pytest", "-q", "-n", "0", "-p", "no:cacheprovider", "-m", "not slow",
                          "tests/test_compiled.py", "-k", "agree_on_robust"],
                         cwd=ROOT, capture_output=True, text=True, timeout=600, env=env)  # fmt: skip
    assert out.returncode == 0 and "1 passed" in out.stdout, out.stdout[-2000:]
