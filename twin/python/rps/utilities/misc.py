"""Pose generators, convergence checks and helpers, in this process's API generation.

``TWIN_RPS_API`` (see :mod:`rps._api`) picks :mod:`rps._v1.misc` or
:mod:`rps._v2.misc`; everything a star import of that module gives (its
functions and the names it imports, e.g. ``np``) is re-exported here, so
``from rps.utilities.misc import *`` brings what the testbed's module brings.
"""

from rps._api import API as _API

if _API == "v1":
    from rps._v1.misc import *  # noqa: F401,F403
else:
    from rps._v2.misc import *  # noqa: F401,F403

    if "ARobotarium" not in globals():  # rps._v2.misc was imported by the simulator module
        try:
            from rps._v2.robotarium import ARobotarium  # noqa: F401
        except ImportError:
            pass
