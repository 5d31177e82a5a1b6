"""The simulator's abstract base class, in this process's API generation."""

from rps._api import API

if API == "v1":
    from rps._v1.robotarium import RobotariumABC  # noqa: F401
else:
    from rps._v2.robotarium import ARobotarium  # noqa: F401
