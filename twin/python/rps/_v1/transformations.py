"""Mappings between single-integrator and unicycle models (classic API, V1).

Unicycle states are ``3 x N`` ``[x; y; theta]`` (m, m, rad), commands ``2 x N``
``[v; omega]`` (m/s, rad/s); single-integrator states/commands are ``2 x N``
(m, m/s). Same in 5ec16db and 8f00bdc. The star-import namespace is the
reference's: ``np`` and the four ``create_*`` factories.
"""

import sys as _sys
from collections.abc import Callable as _Callable

import numpy as np

_R = "Recieved"  # sic: the testbed's messages spell it so


def _check_number(value: object, where: str, what: str) -> None:
    assert isinstance(value, (int, float)), \
        f"In the function {where}, the {what} must be an integer or float. {_R} type {type(value).__name__!r}."


def _check_dynamics_args(dxi: object, poses: object, fn: str, factory: str, inp: str, name: str,
                         dims: str) -> None:
    """The classic argument checks of a returned dynamics map (``dxi``/``dxu`` first)."""
    where = f"In the {fn} function created by the {factory} function"
    assert isinstance(dxi, np.ndarray), \
        f"{where}, the {inp} ({name}) must be a numpy array. {_R} type {type(dxi).__name__!r}."
    assert isinstance(poses, np.ndarray), \
        f"{where}, the current robot poses (poses) must be a numpy array. {_R} type {type(poses).__name__!r}."
    assert dxi.shape[0] == 2, \
        f"{where}, the dimension of the {inp} ({name}) must be 2 ({dims}). {_R} dimension {dxi.shape[0]!r}."
    assert poses.shape[0] == 3, (f"{where}, the dimension of the current pose of each robot must be 3 "
                                 f"([x;y;theta]). {_R} dimension {poses.shape[0]!r}.")
    kind = inp.replace(" inputs", "").replace("the ", "")
    assert dxi.shape[1] == poses.shape[1], (
        f"{where}, the number of {kind} inputs must be equal to the number of current robot poses. "
        f"{_R} a {kind} input array of size {dxi.shape[0]!r} x {dxi.shape[1]!r} and current pose array "
        f"of size {poses.shape[0]!r} x {poses.shape[1]!r}.")


def _unassigned_dxi() -> None:
    """Raise what the reference raises for a non-array ``dxu``.

    Its assertion message reads ``type(dxi)`` while ``dxi`` is an unassigned
    local, so the check fails with this Python's UnboundLocalError instead.
    """
    if _sys.version_info >= (3, 11):
        raise UnboundLocalError("cannot access local variable 'dxi' where it is not associated with a value")
    raise UnboundLocalError("local variable 'dxi' referenced before assignment")


def _heading_projection(factory: str, linear_velocity_gain: float,
                        angular_velocity_limit: float) -> _Callable[[np.ndarray, np.ndarray], np.ndarray]:
    # Both public factories report themselves as create_si_to_uni_dynamics here (sic).
    where = "create_si_to_uni_dynamics"
    _check_number(linear_velocity_gain, where, "linear velocity gain (linear_velocity_gain)")
    _check_number(angular_velocity_limit, where, "angular velocity limit (angular_velocity_limit)")
    assert linear_velocity_gain > 0, (f"In the function {where}, the linear velocity gain (linear_velocity_gain) "
                                      f"must be positive. {_R} {linear_velocity_gain!r}.")
    assert angular_velocity_limit >= 0, (f"In the function {where}, the angular velocity limit "
                                         f"(angular_velocity_limit) must not be negative. "
                                         f"{_R} {angular_velocity_limit!r}.")

    def si_to_uni_dyn(dxi: np.ndarray, poses: np.ndarray) -> np.ndarray:
        _check_dynamics_args(dxi, poses, "si_to_uni_dyn", factory, "single integrator velocity inputs",
                             "dxi", "[x_dot;y_dot]")
        a, b = np.cos(poses[2, :]), np.sin(poses[2, :])
        dxu = np.zeros((2, dxi.shape[1]))
        dxu[0, :] = linear_velocity_gain * (a * dxi[0, :] + b * dxi[1, :])
        # The bearing uses the *gained* forward speed, as the testbed does.
        dxu[1, :] = angular_velocity_limit * np.arctan2(-b * dxi[0, :] + a * dxi[1, :], dxu[0, :]) / (np.pi / 2)
        return dxu

    return si_to_uni_dyn


def create_si_to_uni_dynamics(linear_velocity_gain: float = 1,
                              angular_velocity_limit: float = np.pi
                              ) -> _Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """Single-integrator to unicycle by heading projection.

    ``v = k (cos th u_x + sin th u_y)``, ``omega = w_max atan2(-sin th u_x +
    cos th u_y, v) / (pi/2)``.

    Args:
        linear_velocity_gain: k (int or float > 0, default 1).
        angular_velocity_limit: w_max (rad/s, int or float >= 0, default pi).

    Returns:
        ``si_to_uni_dyn(dxi, poses) -> dxu``: ``dxi`` 2 x N (m/s), ``poses`` 3 x N,
        ``dxu`` 2 x N float64.
    """
    return _heading_projection("create_si_to_uni_dynamics", linear_velocity_gain, angular_velocity_limit)


def create_si_to_uni_dynamics_with_backwards_motion(linear_velocity_gain: float = 1,
                                                    angular_velocity_limit: float = np.pi
                                                    ) -> _Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """Same map as :func:`create_si_to_uni_dynamics` (the testbed's V1 never drives backwards).

    The reference left this a TODO: the output is identical to the forward-only
    map; only the returned function's assertion messages name this factory.
    The factory's own checks name ``create_si_to_uni_dynamics`` (as there).
    Defaults: ``linear_velocity_gain`` 1, ``angular_velocity_limit`` pi rad/s.
    """
    return _heading_projection("create_si_to_uni_dynamics_with_backwards_motion",
                               linear_velocity_gain, angular_velocity_limit)


def create_si_to_uni_mapping(projection_distance: float = 0.05, angular_velocity_limit: float = np.pi
                             ) -> tuple[_Callable[[np.ndarray, np.ndarray], np.ndarray],
                                        _Callable[[np.ndarray], np.ndarray]]:
    """Control a point ``projection_distance`` ahead of each unicycle.

    Args:
        projection_distance: d (m, > 0, default 0.05).
        angular_velocity_limit: omega is clipped to [-limit, limit] (rad/s,
            default pi). Not range-checked (the reference's check tests d again).

    Returns:
        ``(si_to_uni_dyn, uni_to_si_states)``: ``si_to_uni_dyn(dxi, poses)`` gives
        2 x N ``[u . e_fwd; (u . e_left) / d]``; ``uni_to_si_states(poses)`` gives
        the 2 x N points ``p + d e_fwd`` (m).
    """
    where = "create_si_to_uni_mapping"
    _check_number(projection_distance, where, "projection distance of the new control point (projection_distance)")
    _check_number(angular_velocity_limit, where, "maximum angular velocity command (angular_velocity_limit)")
    assert projection_distance > 0, (f"In the function {where}, the projection distance of the new control point "
                                     f"(projection_distance) must be positive. {_R} {projection_distance!r}.")
    d, limit = projection_distance, angular_velocity_limit

    def si_to_uni_dyn(dxi: np.ndarray, poses: np.ndarray) -> np.ndarray:
        _check_dynamics_args(dxi, poses, "si_to_uni_dyn", where, "single integrator velocity inputs",
                             "dxi", "[x_dot;y_dot]")
        cs, ss = np.cos(poses[2, :]), np.sin(poses[2, :])
        dxu = np.zeros((2, dxi.shape[1]))
        dxu[0, :] = cs * dxi[0, :] + ss * dxi[1, :]
        dxu[1, :] = (1 / d) * (-ss * dxi[0, :] + cs * dxi[1, :])
        # Only values beyond the cap change (NaN stays NaN), as with masked assignment.
        dxu[1, dxu[1, :] > limit] = limit
        dxu[1, dxu[1, :] < -limit] = -limit
        return dxu

    def uni_to_si_states(poses: np.ndarray) -> np.ndarray:
        _, n = np.shape(poses)
        xi = np.zeros((2, n))
        xi[0, :] = poses[0, :] + d * np.cos(poses[2, :])
        xi[1, :] = poses[1, :] + d * np.sin(poses[2, :])
        return xi

    return si_to_uni_dyn, uni_to_si_states


def create_uni_to_si_dynamics(projection_distance: float = 0.05) -> _Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """Velocity of the point ``projection_distance`` (m, > 0, default 0.05) ahead of each unicycle.

    Returns:
        ``uni_to_si_dyn(dxu, poses) -> dxi``: ``dxu`` 2 x N ``[v; omega]``,
        ``poses`` 3 x N, ``dxi`` 2 x N ``v e_fwd + d omega e_left`` (m/s).
        (As in the reference, a non-array ``dxu`` fails while building the
        assertion message, with UnboundLocalError.)
    """
    where = "create_uni_to_si_dynamics"
    _check_number(projection_distance, where, "projection distance of the new control point (projection_distance)")
    assert projection_distance > 0, (f"In the function {where}, the projection distance of the new control point "
                                     f"(projection_distance) must be positive. {_R} {projection_distance!r}.")
    d = projection_distance

    def uni_to_si_dyn(dxu: np.ndarray, poses: np.ndarray) -> np.ndarray:
        if __debug__ and not isinstance(dxu, np.ndarray):
            _unassigned_dxi()
        _check_dynamics_args(dxu, poses, "uni_to_si_dyn", where, "unicycle velocity inputs", "dxu", "[v;w]")
        cs, ss = np.cos(poses[2, :]), np.sin(poses[2, :])
        dxi = np.zeros((2, dxu.shape[1]))
        dxi[0, :] = cs * dxu[0, :] - d * ss * dxu[1, :]
        dxi[1, :] = ss * dxu[0, :] + d * cs * dxu[1, :]
        return dxi

    return uni_to_si_dyn
