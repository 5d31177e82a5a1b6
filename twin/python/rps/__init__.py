"""The Robotarium simulator's Python API (``rps``), run in the twin.

A clean-room implementation of both generations of the testbed simulator's
API: V2 (``Robotarium(number_of_robots=..., ...)``, ``debug()``) and v1
(``Robotarium(N, show_figure, ...)``, ``call_at_scripts_end()``). Which one
a process exposes is chosen by ``TWIN_RPS_API`` (see :mod:`rps._api`).
Scripts written for the testbed run unmodified: ``Robotarium.step()`` is one
step of the twin's pipeline (contact physics, the measured sim-to-hardware
gap, the safety barrier filter, damage and safety scores) and the barrier
certificates of :mod:`rps.utilities.barrier_certificates` are solved by the
twin's own filter.

Layout:

- :mod:`rps.robotarium`: the ``Robotarium`` class of the chosen generation.
- :mod:`rps.utilities`: controllers, transformations, graphs, barrier
  certificates, misc helpers and (V2) sensor models.
- :mod:`rps._link`: the link to the twin (``docs/script-link.md``).
- :mod:`rps._v1`, :mod:`rps._v2`: the two generations' implementations.
"""

from __future__ import annotations

import os
import random as _random

import numpy as _np

from rps._api import API
from rps._link import TwinError

__version__ = "0.1.0"
__all__ = ["API", "TwinError", "__version__"]


def _seed_from_env() -> None:
    """Seeds numpy's global generator and :mod:`random` from the run's seed,
    so a script's own random draws are the same for the same seed."""
    seed = os.environ.get("TWIN_SEED")
    if seed is None:
        return
    value = int(seed) % (2**32)
    _np.random.seed(value)
    _random.seed(value)


_seed_from_env()
