"""Distance-sensor simulation (API generation V2 only).

The classic API (V1) has no ``rps.utilities.sensors`` module, so importing it
with ``TWIN_RPS_API=v1`` raises ImportError, as it would on the testbed's V1.
"""

from rps._api import API as _API

if _API == "v1":
    raise ImportError(
        "rps.utilities.sensors exists only in the V2 API of the testbed simulator; this script runs "
        "with TWIN_RPS_API=v1 (the classic API, which has no sensors module). Use TWIN_RPS_API=v2.")

from rps._v2.sensors import *  # noqa: F401,F403,E402
