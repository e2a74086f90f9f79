"""Run a check where numpy computes sin, cos and pow as libm does, as on the machine the golden values came from.

numpy dispatches its own SIMD transcendental functions on a CPU with AVX-512 (numpy-simd-routines, or Intel's
SVML before them), which differ from libm's in the last bits. The project's compiled kernels call libm, and the
committed results were recorded where numpy did too. A check of last bits on such a CPU therefore runs in a child
process whose numpy has its AVX-512 dispatch switched off (``NPY_DISABLE_CPU_FEATURES``, read when numpy is
imported): the same code, with libm's arithmetic.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def own_simd_targets() -> list[str]:
    """numpy's AVX-512 dispatch targets that this CPU runs (empty where numpy's sin and pow are libm's)."""
    if os.environ.get("NPY_DISABLE_CPU_FEATURES"):
        return []
    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:  # numpy < 2
        from numpy.core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    return [t for t in __cpu_dispatch__ if __cpu_features__.get(t) and (t.startswith("AVX512") or t == "X86_V4")]


def run_with_libm(nodeids: list[str]) -> subprocess.CompletedProcess:
    """Run the tests ``nodeids`` in a child pytest whose numpy leaves its AVX-512 functions off."""
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": " ".join(own_simd_targets())}
    return subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-n", "0", *nodeids],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=1800,
    )
