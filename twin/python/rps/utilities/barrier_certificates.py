"""Barrier certificates, in this process's API generation, solved by the twin."""

from rps._api import API

if API == "v1":
    from rps._v1.barrier_certificates import *  # noqa: F401,F403
else:
    from rps._v2.barrier_certificates import *  # noqa: F401,F403
    from rps._v2.barrier_certificates import _solve_qp  # noqa: F401
