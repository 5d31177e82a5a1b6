"""Graph Laplacians and neighbour queries, in this process's API generation.

``TWIN_RPS_API`` (see :mod:`rps._api`) picks :mod:`rps._v1.graph` or
:mod:`rps._v2.graph`; everything a star import of that module gives (its
functions and the names it imports, e.g. ``np``) is re-exported here, so
``from rps.utilities.graph import *`` brings what the testbed's module brings.
"""

from rps._api import API as _API

if _API == "v1":
    from rps._v1.graph import *  # noqa: F401,F403
else:
    from rps._v2.graph import *  # noqa: F401,F403
