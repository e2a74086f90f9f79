"""Keep the caller's global RNGs untouched by libraries that seed them (cma, SB3)."""

from __future__ import annotations

import random
import sys
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

__all__ = ["preserved_global_rngs"]


@contextmanager
def preserved_global_rngs() -> Iterator[None]:
    """Save Python's, numpy's and (if imported) torch's global RNG states; restore them on exit.

    ``cma`` seeds numpy's global RNG and stable-baselines3 seeds all three; inside
    this block they may, and the seeded streams make those libraries
    deterministic, but the caller's global state is as it was afterwards.
    """
    py_state = random.getstate()
    np_state = np.random.get_state()  # noqa: NPY002  (saving the legacy global state is the point)
    torch = sys.modules.get("torch")
    torch_state = torch.get_rng_state() if torch is not None else None
    try:
        yield
    finally:
        random.setstate(py_state)
        np.random.set_state(np_state)  # noqa: NPY002
        torch = sys.modules.get("torch")
        if torch is not None:
            if torch_state is not None:
                torch.set_rng_state(torch_state)
            else:  # torch was imported inside the block: give it a fresh default state
                torch.manual_seed(torch.initial_seed())
