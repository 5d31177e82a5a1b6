"""Mappings between single-integrator and unicycle models (API generation V2).

A unicycle state is a column ``[x; y; theta]`` (m, m, rad) and its command a
column ``[v; omega]`` (m/s, rad/s); a single-integrator state is ``[x; y]``
(m) and its command ``[x_dot; y_dot]`` (m/s). Arrays hold one robot per
column (``2 x N`` / ``3 x N``). Every factory returns plain functions, as the
testbed's simulator does.

The module namespace under ``from ... import *`` is the reference's: ``np``
and the four ``create_*`` factories.
"""

from collections.abc import Callable as _Callable

import numpy as np

_HALF_PI = np.pi / 2


def _dot(a0: np.ndarray, b0: np.ndarray, a1: np.ndarray, b1: np.ndarray) -> np.ndarray:
    """``a0 b0 + a1 b1`` per column, summed from +0 as a dot product is (so never -0.0).

    The sign of a zero matters: these values feed ``atan2``, where
    ``atan2(0, -0) = pi`` but ``atan2(0, 0) = 0``.
    """
    return a0 * b0 + a1 * b1 + 0.0


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Wrap angles (rad) to [-pi, pi] with ``atan2(sin, cos)``."""
    return np.arctan2(np.sin(angle), np.cos(angle))


def _check_gains(linear_velocity_gain: float, angular_velocity_limit: float) -> None:
    assert isinstance(linear_velocity_gain, (int, float)) and linear_velocity_gain > 0, \
        "linear_velocity_gain must be a positive number."
    assert isinstance(angular_velocity_limit, (int, float)) and angular_velocity_limit >= 0, \
        "angular_velocity_limit must be non-negative."


def _check_pair(first: np.ndarray, second: np.ndarray, first_name: str, second_name: str = "states",
                first_rows: int = 2, second_rows: int = 3) -> int:
    """Shape checks shared by the maps (both shapes unpacked first); returns N."""
    rows, n = first.shape
    rows2, n2 = second.shape
    assert rows == first_rows, f"{first_name} must be {first_rows}xN. Got {rows}x{n}."
    assert rows2 == second_rows, f"{second_name} must be {second_rows}xN. Got {rows2}x{n2}."
    assert n == n2, \
        f"{first_name} and {second_name} must have the same number of columns ({n} vs {n2})."
    return n


def create_si_to_uni_dynamics(
    linear_velocity_gain: float = 1,
    angular_velocity_limit: float = np.pi,
) -> _Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """Map single-integrator velocities to unicycle commands by heading projection.

    Args:
        linear_velocity_gain: gain k on the forward projection, ``v = k (u . e_fwd)``
            (dimensionless, default 1, must be > 0).
        angular_velocity_limit: omega_max (rad/s, default pi, must be >= 0);
            ``omega = omega_max * atan2(u . e_left, u . e_fwd) / (pi/2)``, so a
            90 degree heading error gives omega_max (larger errors give up to 2 omega_max).

    Returns:
        ``si_to_uni(dxi, states) -> dxu``: ``dxi`` 2 x N (m/s), ``states`` 3 x N
        (m, m, rad), ``dxu`` 2 x N float64 ``[v; omega]`` (m/s, rad/s).
    """
    _check_gains(linear_velocity_gain, angular_velocity_limit)
    gain, limit = linear_velocity_gain, angular_velocity_limit

    def si_to_uni(dxi: np.ndarray, states: np.ndarray) -> np.ndarray:
        n = _check_pair(dxi, states, "dxi")
        c, s = np.cos(states[2, :]), np.sin(states[2, :])
        forward = _dot(c, dxi[0, :], s, dxi[1, :])
        left = _dot(-s, dxi[0, :], c, dxi[1, :])
        dxu = np.zeros((2, n))
        dxu[0, :] = gain * forward
        dxu[1, :] = limit * np.arctan2(left, forward) / _HALF_PI
        return dxu

    return si_to_uni


def create_si_to_uni_dynamics_with_backwards_motion(
    linear_velocity_gain: float = 1,
    angular_velocity_limit: float = np.pi,
) -> _Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """Like :func:`create_si_to_uni_dynamics`, but a robot may drive backwards.

    When the desired direction is within (-pi/2, pi/2) of the heading the robot
    drives forwards; otherwise (exactly +-pi/2 included) it uses the reversed
    heading ``theta + pi`` and negates ``v``. Here the angular term uses the
    gained speed: ``omega = omega_max * atan2(u . e_left', v') / (pi/2)`` with
    ``v' = k (u . e_fwd')`` on the effective heading.

    Args:
        linear_velocity_gain: k (dimensionless, default 1, > 0).
        angular_velocity_limit: omega_max (rad/s, default pi, >= 0).

    Returns:
        ``si_to_uni(dxi, states) -> dxu`` with the shapes of
        :func:`create_si_to_uni_dynamics`.
    """
    _check_gains(linear_velocity_gain, angular_velocity_limit)
    gain, limit = linear_velocity_gain, angular_velocity_limit

    def si_to_uni(dxi: np.ndarray, states: np.ndarray) -> np.ndarray:
        n = _check_pair(dxi, states, "dxi")
        theta = states[2, :]
        error = _wrap(np.arctan2(dxi[1, :], dxi[0, :]) - theta)
        ahead = (error > -_HALF_PI) & (error < _HALF_PI)
        heading = np.where(ahead, theta, _wrap(theta + np.pi))
        c, s = np.cos(heading), np.sin(heading)
        v = gain * _dot(c, dxi[0, :], s, dxi[1, :])
        dxu = np.zeros((2, n))
        dxu[1, :] = limit * np.arctan2(_dot(-s, dxi[0, :], c, dxi[1, :]), v) / _HALF_PI
        dxu[0, :] = np.where(ahead, 1, -1) * v
        return dxu

    return si_to_uni


def create_si_to_uni_mapping(
    projection_distance: float = 0.05,
) -> tuple[_Callable[[np.ndarray, np.ndarray], np.ndarray], _Callable[[np.ndarray], np.ndarray]]:
    """Near-identity diffeomorphism: control a point ``d`` ahead of each unicycle.

    Args:
        projection_distance: d (m, default 0.05, must be > 0).

    Returns:
        ``(si_to_uni_dyn, uni_to_si_states)``:

        * ``si_to_uni_dyn(dxi, states) -> dxu``: ``dxi`` 2 x N (m/s) is the
          velocity of the projected point, ``states`` 3 x N; ``dxu`` 2 x N with
          ``v = u . e_fwd`` and ``omega = (u . e_left) / d`` (no limit).
        * ``uni_to_si_states(states) -> xi``: 2 x N points ``p + d e_fwd`` (m).
    """
    assert isinstance(projection_distance, (int, float)) and projection_distance > 0, \
        "projection_distance must be a positive number."
    d = projection_distance
    inv_d = 1 / d

    def si_to_uni(dxi: np.ndarray, states: np.ndarray) -> np.ndarray:
        n = _check_pair(dxi, states, "dxi")
        c, s = np.cos(states[2, :]), np.sin(states[2, :])
        dxu = np.zeros((2, n))
        dxu[0, :] = _dot(c, dxi[0, :], s, dxi[1, :])
        dxu[1, :] = _dot(inv_d * -s, dxi[0, :], inv_d * c, dxi[1, :])
        return dxu

    def uni_to_si(states: np.ndarray) -> np.ndarray:
        assert states.shape[0] == 3, f"states must be 3xN. Got {states.shape[0]}x{states.shape[1]}."
        return states[0:2, :] + d * np.array([np.cos(states[2, :]), np.sin(states[2, :])])

    return si_to_uni, uni_to_si


def create_uni_to_si_mapping(
    projection_distance: float = 0.05,
) -> tuple[_Callable[[np.ndarray, np.ndarray], np.ndarray], _Callable[[np.ndarray, np.ndarray], np.ndarray]]:
    """Inverse of :func:`create_si_to_uni_mapping`.

    Args:
        projection_distance: d (m, default 0.05, must be > 0).

    Returns:
        ``(uni_to_si_dyn, si_to_uni_states)``:

        * ``uni_to_si_dyn(dxu, states) -> dxi``: velocity (2 x N, m/s) of the
          point ``d`` ahead, ``v e_fwd + d omega e_left``.
        * ``si_to_uni_states(uni_states, si_states) -> xy``: 2 x N unicycle
          positions ``xi - d e_fwd`` (m), headings from ``uni_states`` (3 x N).
    """
    assert isinstance(projection_distance, (int, float)) and projection_distance > 0, \
        "projection_distance must be a positive number."
    d = projection_distance

    def uni_to_si(dxu: np.ndarray, states: np.ndarray) -> np.ndarray:
        n = _check_pair(dxu, states, "dxu")
        c, s = np.cos(states[2, :]), np.sin(states[2, :])
        dxi = np.zeros((2, n))
        dxi[0, :] = _dot(c, dxu[0, :], -s * d, dxu[1, :])
        dxi[1, :] = _dot(s, dxu[0, :], c * d, dxu[1, :])
        return dxi

    def si_to_uni(uni_states: np.ndarray, si_states: np.ndarray) -> np.ndarray:
        _check_pair(uni_states, si_states, "uni_states", "si_states", 3, 2)
        return si_states[0:2, :] - d * np.array([np.cos(uni_states[2, :]), np.sin(uni_states[2, :])])

    return uni_to_si, si_to_uni
