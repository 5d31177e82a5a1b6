"""Barrier certificates of the simulator's V2 API, solved by the twin.

Each function returns a filter with the signature and defaults of V2's: the
single-integrator QP

    min sum_i |u_i - u_hat_i|^2  subject to
    -2 e_ij^T u_i + 2 e_ij^T u_j <= gamma h_ij^3,   h_ij = |x_i - x_j|^2 - r^2,
    walls (with a boundary):  u_y <= 0.4 gamma (y_max - r/2 - y)^3, ...,
    an octagon around the disc of radius ``magnitude_limit`` per robot,

is sent to the twin, which solves it with its own barrier filter (no
cvxopt). As on the testbed, fewer than two robots pass through unchanged,
and a QP that cannot be solved warns "... QP failed ..." and commands zero
velocities. Unicycle versions certify the point ``projection_distance``
ahead of each robot with the radius ``safety_radius + 2 projection_distance``.
"""

from __future__ import annotations

import math
import warnings
from typing import Callable, Optional

import numpy as np
from numpy.typing import NDArray

from rps._link import SOLVED, Link
from rps._v2.transformations import create_si_to_uni_mapping, create_uni_to_si_mapping

Array = NDArray[np.floating]

#: The octagon's face offsets relative to the magnitude limit: V2's
#: certificate without walls has its first face (``u_x <= limit``) at the
#: limit itself, every other face at ``limit cos(pi/8)``.
_COS8 = math.cos(math.pi / 8)
_FACES_PLAIN = np.array([1.0] + [_COS8] * 7)
_FACES_WALLED = np.full(8, _COS8)


def _solve_qp(N: int, vhat: Array, A: Array, b: Array) -> Optional[NDArray[np.float64]]:
    """Solves ``min ||v - vhat||^2`` s.t. ``A v <= b`` for ``v`` 2 x N
    (stacked robot by robot); returns v (2 x N) or None on failure."""
    f = -np.asarray(vhat, dtype=float).reshape(-1, order="F")
    status, x = Link.get().qp(None, f, np.asarray(A, dtype=float), np.asarray(b, dtype=float).reshape(-1))
    if status != SOLVED:
        return None
    return np.reshape(x, (2, N), order="F")


def _si_filter(
    safety_radius: float,
    barrier_gain: float,
    magnitude_limit: float,
    boundary: Optional[Array],
    name: str,
) -> Callable[[Array, Array], NDArray[np.float64]]:
    faces = (_FACES_WALLED if boundary is not None else _FACES_PLAIN) * magnitude_limit

    def barrier_certificate(dxi: Array, x: Array) -> NDArray[np.float64]:
        N = dxi.shape[1]
        if N < 2:
            return dxi
        status, u = Link.get().barrier(x[:2, :], dxi, safety_radius, barrier_gain, boundary, faces)
        if status != SOLVED:
            warnings.warn(f"{name}: QP failed. Commanding zero velocities.")
            return np.zeros((2, N))
        return u

    return barrier_certificate


def create_si_barrier_certificate(
    safety_radius: float = 0.15, barrier_gain: float = 100.0, magnitude_limit: float = 0.2
) -> Callable[[Array, Array], NDArray[np.float64]]:
    """Inter-robot collision avoidance for single integrators.

    Returns ``f(dxi, x)``: ``dxi`` the 2 x N nominal velocities (m/s), ``x``
    the 2 x N (or 3 x N) states (m); the result is the safe 2 x N velocities.
    """
    return _si_filter(safety_radius, barrier_gain, magnitude_limit, None, "create_si_barrier_certificate")


def create_si_barrier_certificate_with_boundary(
    safety_radius: float = 0.15,
    barrier_gain: float = 100.0,
    magnitude_limit: float = 0.2,
    boundary_points: Optional[Array] = None,
) -> Callable[[Array, Array], NDArray[np.float64]]:
    """As :func:`create_si_barrier_certificate`, and keeps the robots inside
    ``boundary_points`` ``[x_min, x_max, y_min, y_max]`` (default
    ``[-1.7, 1.7, -1.1, 1.1]``)."""
    bp = np.array([-1.7, 1.7, -1.1, 1.1]) if boundary_points is None else np.asarray(boundary_points, dtype=float)
    return _si_filter(
        safety_radius, barrier_gain, magnitude_limit, bp, "create_si_barrier_certificate_with_boundary"
    )


def create_uni_barrier_certificate(
    barrier_gain: float = 100.0,
    safety_radius: float = 0.15,
    projection_distance: float = 0.05,
    velocity_magnitude_limit: float = 0.2,
) -> Callable[[Array, Array], NDArray[np.float64]]:
    """Inter-robot collision avoidance for unicycles, through the point
    ``projection_distance`` ahead of each robot.

    Returns ``f(dxu, x)``: ``dxu`` the 2 x N nominal ``[v; omega]``, ``x`` the
    3 x N poses; the result is the safe 2 x N ``[v; omega]``.
    """
    si_to_uni_dyn, uni_to_si_states = create_si_to_uni_mapping(projection_distance=projection_distance)
    uni_to_si_dyn, _ = create_uni_to_si_mapping(projection_distance=projection_distance)
    faces = _FACES_PLAIN * velocity_magnitude_limit
    radius = safety_radius + 2 * projection_distance

    def barrier_unicycle(dxu: Array, x: Array) -> NDArray[np.float64]:
        N = dxu.shape[1]
        if N < 2:
            return dxu
        xi = uni_to_si_states(x)
        dxi = uni_to_si_dyn(dxu, x)
        status, safe = Link.get().barrier(xi, dxi, radius, barrier_gain, None, faces)
        if status != SOLVED:
            warnings.warn("create_uni_barrier_certificate: Safety QP failed. Commanding zero velocities.")
            return np.zeros((2, N))
        return si_to_uni_dyn(safe, x)

    return barrier_unicycle


def create_uni_barrier_certificate_with_boundary(
    safety_radius: float = 0.12,
    barrier_gain: float = 150.0,
    projection_distance: float = 0.03,
    velocity_magnitude_limit: float = 0.2,
    boundary_points: Optional[Array] = None,
) -> Callable[..., NDArray[np.float64]]:
    """As :func:`create_uni_barrier_certificate`, keeping the robots inside
    ``boundary_points`` (default the arena ``[-1.6, 1.6, -1.0, 1.0]``).

    Returns ``f(dxu, x, obstacles=None)``; ``obstacles`` (2 x M points) are
    avoided like robots standing still (they enter the QP as robots with a
    zero nominal velocity).
    """
    si_to_uni_dyn, uni_to_si_states = create_si_to_uni_mapping(projection_distance=projection_distance)
    uni_to_si_dyn, _ = create_uni_to_si_mapping(projection_distance=projection_distance)
    bp = np.array([-1.6, 1.6, -1.0, 1.0]) if boundary_points is None else np.asarray(boundary_points, dtype=float)
    faces = _FACES_WALLED * velocity_magnitude_limit
    radius = safety_radius + 2 * projection_distance

    def barrier_unicycle(dxu: Array, x: Array, obstacles: Optional[Array] = None) -> NDArray[np.float64]:
        N = dxu.shape[1]
        if N < 2:
            return dxu
        xi = uni_to_si_states(x)
        dxi = uni_to_si_dyn(dxu, x)
        if obstacles is not None and np.size(obstacles) > 0:
            obstacles = np.asarray(obstacles, dtype=float)
            xi = np.hstack((xi, obstacles))
            dxi = np.hstack((dxi, np.zeros((2, obstacles.shape[1]))))
        status, safe = Link.get().barrier(xi, dxi, radius, barrier_gain, bp, faces)
        if status != SOLVED:
            warnings.warn(
                "create_uni_barrier_certificate_with_boundary: Safety QP failed. Commanding zero velocities."
            )
            return np.zeros((2, N))
        return si_to_uni_dyn(safe[:, :N], x)

    return barrier_unicycle
