"""``Robotarium``, in the API generation of this process (see :mod:`rps._api`)."""

from rps._api import API

if API == "v1":
    from rps._v1.robotarium import *  # noqa: F401,F403
    from rps._v1.robotarium import Robotarium, RobotariumABC  # noqa: F401
else:
    from rps._v2.robotarium import *  # noqa: F401,F403
    from rps._v2.robotarium import ARobotarium, Robotarium  # noqa: F401
