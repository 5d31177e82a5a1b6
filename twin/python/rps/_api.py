"""Which generation of the testbed simulator's API this process exposes.

The twin sets ``TWIN_RPS_API`` to ``v1`` (the classic API,
``call_at_scripts_end``) or ``v2`` (the current one, ``debug``) before it starts
a script; the default is ``v2``. The two generations are not compatible (same
names, other defaults), so the modules under :mod:`rps.utilities` and
:mod:`rps.robotarium` re-export one of :mod:`rps._v1` or :mod:`rps._v2`.
"""

from __future__ import annotations

import os
from typing import Literal

ApiGeneration = Literal["v1", "v2"]


def _read() -> ApiGeneration:
    value = os.environ.get("TWIN_RPS_API", "v2").strip().lower()
    if value not in ("v1", "v2"):
        raise ImportError(f"TWIN_RPS_API must be 'v1' or 'v2', not {value!r}")
    return value  # type: ignore[return-value]


API: ApiGeneration = _read()
