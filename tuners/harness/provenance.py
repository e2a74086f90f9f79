"""Provenance of a result: the code and the machine that produced it, stored in every leaderboard row.

:func:`provenance` gives the versions of Python and of the packages a result
depends on (numpy, scipy, gymnasium, stable-baselines3, torch, numba, the project),
the simulator backend that ran, the git revision of the project's checkout (and
whether it had uncommitted changes) when there is one, and the machine. It is
computed once a process. :func:`fingerprint` is what must match for two rows to
come from the same code: the summary warns when a table mixes fingerprints.
"""

from __future__ import annotations

import os
import platform
import subprocess
from functools import lru_cache
from importlib import metadata
from pathlib import Path

from tuners.harness.rows import fingerprint

__all__ = ["provenance", "fingerprint", "PACKAGES"]

#: Distributions whose versions are recorded (the project's own is "wmrtrack").
PACKAGES = ("numpy", "scipy", "gymnasium", "stable-baselines3", "torch", "numba", "wmrtrack")
_ROOT = Path(__file__).resolve().parents[2]  # the checkout (tuners/harness/ is two levels down)


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def _git(*args: str) -> str | None:
    if not (_ROOT / ".git").exists():
        return None
    try:
        out = subprocess.run(["git", "-C", str(_ROOT), *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


@lru_cache(maxsize=1)
def provenance() -> dict:
    """The code and machine of this process (a JSON-ready dict; cached)."""
    from wmr_gym.jit import resolve_backend

    revision = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no") if revision else None
    return {
        "python": platform.python_version(),
        "packages": {name: _version(name) for name in PACKAGES},
        "backend": resolve_backend(None),
        "git_revision": revision,
        "git_dirty": bool(status) if status is not None else None,
        "machine": {
            "node": platform.node(),
            "platform": platform.platform(),
            "processor": platform.machine(),
            "cpus": os.cpu_count(),
        },
    }
