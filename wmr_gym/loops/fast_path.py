"""The compiled loop's fast path: the kernels it calls directly instead of through a function pointer.

numba cannot inline a call through a first-class function, and the paper's law pair and plant step are 8-11 % of an
episode (docs/decisions/0008-direct-calls-for-the-paper-pair.md). So the loop calls one registered pair of laws and
one registered plant step by name, inlined, and every other law or plant through its pointer. The loop itself names no
controller and no plant: a controller's module (or a plant's) registers its kernels here when it is imported, and
:mod:`wmr_gym.loops.compiled` reads them when it compiles. This module sits below both (docs/architecture.md, "The
layers of wmr_gym"): it imports nothing of the package."""

from __future__ import annotations

from collections.abc import Callable

__all__ = ["ROLES", "register_direct_calls", "direct_calls"]

#: The roles of the direct calls: the kinematic law, the dynamic law, the plant step.
ROLES = ("kin", "dyn", "adv")

_DIRECT: dict[str, Callable | None] = dict.fromkeys(ROLES)


def register_direct_calls(**kernels: Callable) -> None:
    """Register the kernel the loop calls directly for each given role (``kin=``, ``dyn=``, ``adv=``).

    One kernel a role: registering another in a role already taken raises ValueError (the machine code
    the disk cache keeps was compiled for the first; docs/decisions/0008-direct-calls-for-the-paper-pair.md).
    """
    for role, fn in kernels.items():
        if role not in ROLES:
            raise ValueError(f"unknown direct-call role {role!r}; valid: {list(ROLES)}")
        if _DIRECT[role] is not None and _DIRECT[role] is not fn:
            raise ValueError(f"the loop's direct {role} call is already {_DIRECT[role].__name__}")
        _DIRECT[role] = fn


def direct_calls() -> dict[str, Callable]:
    """The registered kernel of each role; RuntimeError if one is missing (``import wmr_gym`` registers them)."""
    missing = [r for r, fn in _DIRECT.items() if fn is None]
    if missing:
        raise RuntimeError(f"no direct-call kernel registered for {missing}: import wmr_gym first")
    return dict(_DIRECT)
