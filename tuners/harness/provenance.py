"""Provenance of a result: the code and the machine that produced it, stored in every leaderboard row.

:func:`provenance` gives the versions of Python and of the packages a result
depends on (numpy, scipy, gymnasium, stable-baselines3, torch, numba, the project),
the simulator backend that ran, the git revision of the project's checkout (and
whether its code had uncommitted changes) when there is one, and the machine: its
CPU model and the CPU flags that change floating-point results in their last bits
(:func:`cpu_identity`). It is
computed once a process.

"Dirty" means code: changes under :data:`RESULTS` (the results the project
writes, such as the study's committed cells, which a grid running in a worktree
rewrites as it goes) do not count, so that a row from a clean worktree is not
marked as if its code had been edited. :func:`fingerprint` is what must match for two rows to
come from the same code: the summary warns when a table mixes fingerprints.
"""

from __future__ import annotations

import hashlib
import os
import platform
import subprocess
from functools import lru_cache
from importlib import metadata
from pathlib import Path

from tuners.harness.rows import fingerprint

__all__ = ["provenance", "fingerprint", "checkout_state", "cpu_identity", "PACKAGES", "RESULTS", "NUMERIC_FLAGS"]

#: Distributions whose versions are recorded (the project's own is "wmrtrack").
PACKAGES = ("numpy", "scipy", "gymnasium", "stable-baselines3", "torch", "numba", "wmrtrack")
#: The folder of a checkout that holds results, not code: its changes do not make the checkout dirty.
RESULTS = "docs/results"
_ROOT = Path(__file__).resolve().parents[2]  # the checkout (tuners/harness/ is two levels down)


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def _git(root: Path, *args: str) -> str | None:
    if not (root / ".git").exists():
        return None
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def checkout_state(root: Path) -> tuple[str | None, bool | None]:
    """(HEAD's revision, whether tracked files outside :data:`RESULTS` have uncommitted changes) of the git
    checkout at ``root``; (None, None) when it is not one (an installed wheel, say) or git is missing."""
    revision = _git(root, "rev-parse", "HEAD")
    if revision is None:
        return None, None
    status = _git(root, "status", "--porcelain", "--untracked-files=no", "--", ".", f":(exclude){RESULTS}")
    return revision, (bool(status) if status is not None else None)


#: The CPU flags that change what floating-point code computes in its last bits (vector widths and fused
#: multiply-add select other kernels in numpy's ufuncs and glibc's libm): recorded by name in a row.
NUMERIC_FLAGS = ("sse2", "sse4_1", "sse4_2", "avx", "avx2", "fma", "avx512f", "avx512dq", "avx512vl", "asimd", "sve")


def cpu_identity(cpuinfo: str | os.PathLike = "/proc/cpuinfo") -> dict:
    """The CPU's model, the :data:`NUMERIC_FLAGS` it has, and a digest of all its flags (Linux's ``cpuinfo``;
    the model alone, from :mod:`platform`, elsewhere). Two rows whose last bits differ may come from two
    machines: this tells them apart."""
    model, flags = platform.processor() or None, []
    try:
        text = Path(cpuinfo).read_text(errors="replace")
    except OSError:
        text = ""
    for line in text.splitlines():
        key, _, value = line.partition(":")
        key = key.strip().lower()
        if key in ("model name", "cpu model", "hardware") and value.strip() and model in (None, "", "x86_64"):
            model = value.strip()
        elif key in ("flags", "features") and not flags:
            flags = sorted(value.split())
    out: dict = {"cpu_model": model}
    if flags:
        out["cpu_flags"] = [f for f in NUMERIC_FLAGS if f in flags]
        out["cpu_flags_sha"] = hashlib.sha256(" ".join(flags).encode()).hexdigest()[:16]
    return out


@lru_cache(maxsize=1)
def provenance() -> dict:
    """The code and machine of this process (a JSON-ready dict; cached)."""
    from wmr_gym.jit import resolve_backend

    revision, dirty = checkout_state(_ROOT)
    return {
        "python": platform.python_version(),
        "packages": {name: _version(name) for name in PACKAGES},
        "backend": resolve_backend(None),
        "git_revision": revision,
        "git_dirty": dirty,
        "machine": {
            "node": platform.node(),
            "platform": platform.platform(),
            "processor": platform.machine(),
            "cpus": os.cpu_count(),
            **cpu_identity(),
        },
    }
