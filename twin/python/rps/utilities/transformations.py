"""Single-integrator / unicycle mappings, in this process's API generation.

``TWIN_RPS_API`` (see :mod:`rps._api`) picks :mod:`rps._v1.transformations` or
:mod:`rps._v2.transformations`; everything a star import of that module gives (its
functions and the names it imports, e.g. ``np``) is re-exported here, so
``from rps.utilities.transformations import *`` brings what the testbed's module brings.
"""

from rps._api import API as _API

if _API == "v1":
    from rps._v1.transformations import *  # noqa: F401,F403
else:
    from rps._v2.transformations import *  # noqa: F401,F403
