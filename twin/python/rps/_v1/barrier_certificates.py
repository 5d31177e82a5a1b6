"""Barrier certificates of the simulator's classic (v1) API, solved by the
twin.

The v1 single-integrator certificate first scales every nominal velocity
longer than ``magnitude_limit`` down to it (in place, as v1 does), then
solves ``min sum_i |u_i - u_hat_i|^2`` subject to the pair rows
``-2 e_ij^T u_i + 2 e_ij^T u_j <= gamma h_ij^3`` (and, with a boundary, the
walls ``u_y <= 0.4 gamma (y_max - r/2 - y)^3``, ...), with no speed rows.
The unicycle versions certify the point ``projection_distance`` ahead with
the radius ``safety_radius + projection_distance`` (v1's choice). The
differential-drive certificates solve v1's robust QP over wheel speeds. The
twin solves every QP (no cvxopt or quadprog needed); one that cannot be
solved warns "... QP failed ..." and commands zero velocities.
"""

from __future__ import annotations

import warnings
from typing import Any, Callable

import numpy as np
from numpy.typing import NDArray

from rps._link import SOLVED, Link
from rps._v1.transformations import create_si_to_uni_mapping, create_uni_to_si_dynamics

Array = NDArray[np.floating]
Filter = Callable[..., NDArray[np.float64]]


def _check_gains(name: str, barrier_gain: Any, safety_radius: Any, magnitude_limit: Any) -> None:
    assert isinstance(barrier_gain, (int, float)), (
        f"In the function {name}, the barrier gain (barrier_gain) must be an integer or float. "
        f"Recieved type {type(barrier_gain).__name__!r}."
    )
    assert isinstance(safety_radius, (int, float)), (
        f"In the function {name}, the safe distance between robots (safety_radius) must be an integer or "
        f"float. Recieved type {type(safety_radius).__name__!r}."
    )
    assert isinstance(magnitude_limit, (int, float)), (
        f"In the function {name}, the maximum linear velocity of the robot (magnitude_limit) must be an "
        f"integer or float. Recieved type {type(magnitude_limit).__name__!r}."
    )
    assert barrier_gain > 0, (
        f"In the function {name}, the barrier gain (barrier_gain) must be positive. Recieved {barrier_gain!r}."
    )
    assert safety_radius >= 0.12, (
        f"In the function {name}, the safe distance between robots (safety_radius) must be greater than or "
        "equal to the diameter of the robot (0.12m) plus the distance to the look ahead point used in the "
        f"diffeomorphism if that is being used. Recieved {safety_radius!r}."
    )
    assert magnitude_limit > 0, (
        f"In the function {name}, the maximum linear velocity of the robot (magnitude_limit) must be "
        f"positive. Recieved {magnitude_limit!r}."
    )
    assert magnitude_limit <= 0.2, (
        f"In the function {name}, the maximum linear velocity of the robot (magnitude_limit) must be less "
        f"than the max speed of the robot (0.2m/s). Recieved {magnitude_limit!r}."
    )


def _check_si_inputs(name: str, dxi: Any, x: Any) -> None:
    where = f"In the function created by the {name} function"
    assert isinstance(dxi, np.ndarray), (
        f"{where}, the single-integrator robot velocity command (dxi) must be a numpy array. "
        f"Recieved type {type(dxi).__name__!r}."
    )
    assert isinstance(x, np.ndarray), (
        f"{where}, the robot states (x) must be a numpy array. Recieved type {type(x).__name__!r}."
    )
    assert x.shape[0] == 2, (
        f"{where}, the dimension of the single integrator robot states (x) must be 2 ([x;y]). "
        f"Recieved dimension {x.shape[0]!r}."
    )
    assert dxi.shape[0] == 2, (
        f"{where}, the dimension of the robot single integrator velocity command (dxi) must be 2 "
        f"([x_dot;y_dot]). Recieved dimension {dxi.shape[0]!r}."
    )
    assert x.shape[1] == dxi.shape[1], (
        f"{where}, the number of robot states (x) must be equal to the number of robot single integrator "
        f"velocity commands (dxi). Recieved a current robot pose input array (x) of size {x.shape[0]!r} x "
        f"{x.shape[1]!r} and single integrator velocity array (dxi) of size {dxi.shape[0]!r} x {dxi.shape[1]!r}."
    )


def _check_uni_inputs(name: str, dxu: Any, x: Any) -> None:
    where = f"In the function created by the {name} function"
    assert isinstance(dxu, np.ndarray), (
        f"{where}, the unicycle robot velocity command (dxu) must be a numpy array. "
        f"Recieved type {type(dxu).__name__!r}."
    )
    assert isinstance(x, np.ndarray), (
        f"{where}, the robot states (x) must be a numpy array. Recieved type {type(x).__name__!r}."
    )
    assert x.shape[0] == 3, (
        f"{where}, the dimension of the unicycle robot states (x) must be 3 ([x;y;theta]). "
        f"Recieved dimension {x.shape[0]!r}."
    )
    assert dxu.shape[0] == 2, (
        f"{where}, the dimension of the robot unicycle velocity command (dxu) must be 2 ([v;w]). "
        f"Recieved dimension {dxu.shape[0]!r}."
    )
    assert x.shape[1] == dxu.shape[1], (
        f"{where}, the number of robot states (x) must be equal to the number of robot unicycle velocity "
        f"commands (dxu). Recieved a current robot pose input array (x) of size {x.shape[0]!r} x "
        f"{x.shape[1]!r} and single integrator velocity array (dxi) of size {dxu.shape[0]!r} x {dxu.shape[1]!r}."
    )


def _normalize(dxi: Array, magnitude_limit: float) -> None:
    """Scales (in place) every column longer than ``magnitude_limit`` to it."""
    norms = np.linalg.norm(dxi, 2, 0)
    over = norms > magnitude_limit
    dxi[:, over] *= magnitude_limit / norms[over]


def _pair_rows(x: Array, safety_radius: float, gain_of_h: Callable[[float], float]) -> tuple[np.ndarray, np.ndarray]:
    """The pair rows ``-2 e^T u_i + 2 e^T u_j <= g(h) h^3`` of all robots."""
    N = x.shape[1]
    rows = N * (N - 1) // 2
    A = np.zeros((rows, 2 * N))
    b = np.zeros(rows)
    k = 0
    for i in range(N - 1):
        for j in range(i + 1, N):
            e = x[:2, i] - x[:2, j]
            h = float(e @ e) - safety_radius**2
            A[k, 2 * i : 2 * i + 2] = -2 * e
            A[k, 2 * j : 2 * j + 2] = 2 * e
            b[k] = gain_of_h(h) * h**3
            k += 1
    return A, b


def _solve(N: int, dxi: Array, A: np.ndarray, b: np.ndarray, name: str) -> NDArray[np.float64]:
    f = -np.reshape(dxi, 2 * N, order="F")
    status, u = Link.get().qp(None, f, A, b)
    if status != SOLVED:
        warnings.warn(f"{name}: QP failed. Commanding zero velocities.")
        return np.zeros((2, N))
    return np.reshape(u, (2, N), order="F")


def create_single_integrator_barrier_certificate(
    barrier_gain: float = 100, safety_radius: float = 0.17, magnitude_limit: float = 0.2
) -> Filter:
    """Inter-robot collision avoidance for single integrators (v1).

    Returns ``f(dxi, x)`` for 2 x N velocities and 2 x N states.
    """
    name = "create_single_integrator_barrier_certificate"
    _check_gains(name, barrier_gain, safety_radius, magnitude_limit)

    def f(dxi: Array, x: Array) -> NDArray[np.float64]:
        _check_si_inputs(name, dxi, x)
        N = dxi.shape[1]
        _normalize(dxi, magnitude_limit)
        if N < 2:
            return np.array(dxi, dtype=float)
        status, u = Link.get().barrier(x, dxi, safety_radius, barrier_gain, None, None)
        if status != SOLVED:
            warnings.warn(f"{name}: QP failed. Commanding zero velocities.")
            return np.zeros((2, N))
        return u

    return f


def create_single_integrator_barrier_certificate_with_boundary(
    barrier_gain: float = 100,
    safety_radius: float = 0.17,
    magnitude_limit: float = 0.2,
    boundary_points: Array = np.array([-1.6, 1.6, -1.0, 1.0]),
) -> Filter:
    """As :func:`create_single_integrator_barrier_certificate`, keeping the
    robots inside ``boundary_points`` ``[x_min, x_max, y_min, y_max]``."""
    name = "create_single_integrator_barrier_certificate"
    _check_gains(name, barrier_gain, safety_radius, magnitude_limit)
    bp = np.asarray(boundary_points, dtype=float)

    def f(dxi: Array, x: Array) -> NDArray[np.float64]:
        _check_si_inputs(name, dxi, x)
        N = dxi.shape[1]
        _normalize(dxi, magnitude_limit)
        status, u = Link.get().barrier(x, dxi, safety_radius, barrier_gain, bp, None)
        if status != SOLVED:
            warnings.warn(f"{name}_with_boundary: QP failed. Commanding zero velocities.")
            return np.zeros((2, N))
        return u

    return f


def create_single_integrator_barrier_certificate2(
    barrier_gain: float = 100,
    unsafe_barrier_gain: float = 1e6,
    safety_radius: float = 0.17,
    magnitude_limit: float = 0.2,
) -> Filter:
    """As :func:`create_single_integrator_barrier_certificate`, with the gain
    ``unsafe_barrier_gain`` on pairs already closer than ``safety_radius``."""
    name = "create_single_integrator_barrier_certificate2"
    _check_gains(name, barrier_gain, safety_radius, magnitude_limit)
    assert isinstance(unsafe_barrier_gain, (int, float)) and unsafe_barrier_gain > 0, (
        f"In the function {name}, the barrier gain if outside the safe set (unsafe_barrier_gain) must be "
        f"positive. Recieved {unsafe_barrier_gain!r}."
    )

    def f(dxi: Array, x: Array) -> NDArray[np.float64]:
        _check_si_inputs(name, dxi, x)
        N = dxi.shape[1]
        A, b = _pair_rows(x, safety_radius, lambda h: barrier_gain if h >= 0 else unsafe_barrier_gain)
        _normalize(dxi, magnitude_limit)
        if N < 2:
            return np.array(dxi, dtype=float)
        return _solve(N, dxi, A, b, name)

    return f


def _unicycle(si_barrier: Filter, projection_distance: float, name: str) -> Filter:
    si_to_uni_dyn, uni_to_si_states = create_si_to_uni_mapping(projection_distance=projection_distance)
    uni_to_si_dyn = create_uni_to_si_dynamics(projection_distance=projection_distance)

    def f(dxu: Array, x: Array) -> NDArray[np.float64]:
        _check_uni_inputs(name, dxu, x)
        x_si = uni_to_si_states(x)
        dxi = uni_to_si_dyn(dxu, x)
        dxi = si_barrier(dxi, x_si)
        return si_to_uni_dyn(dxi, x)

    return f


def _check_uni_params(
    name: str, barrier_gain: Any, safety_radius: Any, projection_distance: Any, magnitude_limit: Any
) -> None:
    for label, value in (
        ("the barrier gain (barrier_gain)", barrier_gain),
        ("the safe distance between robots (safety_radius)", safety_radius),
        (
            "the projected point distance for the diffeomorphism between sinlge integrator and unicycle "
            "(projection_distance)",
            projection_distance,
        ),
        ("the maximum linear velocity of the robot (magnitude_limit)", magnitude_limit),
    ):
        assert isinstance(value, (int, float)), (
            f"In the function {name}, {label} must be an integer or float. Recieved type {type(value).__name__!r}."
        )
    assert barrier_gain > 0, (
        f"In the function {name}, the barrier gain (barrier_gain) must be positive. Recieved {barrier_gain!r}."
    )
    assert safety_radius >= 0.12, (
        f"In the function {name}, the safe distance between robots (safety_radius) must be greater than or "
        f"equal to the diameter of the robot (0.12m). Recieved {safety_radius!r}."
    )
    assert projection_distance > 0, (
        f"In the function {name}, the projected point distance for the diffeomorphism between sinlge "
        f"integrator and unicycle (projection_distance) must be positive. Recieved {projection_distance!r}."
    )
    assert magnitude_limit > 0, (
        f"In the function {name}, the maximum linear velocity of the robot (magnitude_limit) must be "
        f"positive. Recieved {magnitude_limit!r}."
    )
    assert magnitude_limit <= 0.2, (
        f"In the function {name}, the maximum linear velocity of the robot (magnitude_limit) must be less "
        f"than the max speed of the robot (0.2m/s). Recieved {magnitude_limit!r}."
    )


def create_unicycle_barrier_certificate(
    barrier_gain: float = 100,
    safety_radius: float = 0.12,
    projection_distance: float = 0.05,
    magnitude_limit: float = 0.2,
) -> Filter:
    """Inter-robot collision avoidance for unicycles (v1), through the point
    ``projection_distance`` ahead. Returns ``f(dxu, x)`` for 2 x N ``[v; w]``
    and 3 x N poses."""
    name = "create_unicycle_barrier_certificate"
    _check_uni_params(name, barrier_gain, safety_radius, projection_distance, magnitude_limit)
    si = create_single_integrator_barrier_certificate(
        barrier_gain=barrier_gain, safety_radius=safety_radius + projection_distance
    )
    return _unicycle(si, projection_distance, name)


def create_unicycle_barrier_certificate_with_boundary(
    barrier_gain: float = 100,
    safety_radius: float = 0.12,
    projection_distance: float = 0.05,
    magnitude_limit: float = 0.2,
    boundary_points: Array = np.array([-1.6, 1.6, -1.0, 1.0]),
) -> Filter:
    """As :func:`create_unicycle_barrier_certificate`, keeping the robots
    inside ``boundary_points``."""
    name = "create_unicycle_barrier_certificate"
    _check_uni_params(name, barrier_gain, safety_radius, projection_distance, magnitude_limit)
    si = create_single_integrator_barrier_certificate_with_boundary(
        barrier_gain=barrier_gain, safety_radius=safety_radius + projection_distance, boundary_points=boundary_points
    )
    return _unicycle(si, projection_distance, name)


def create_unicycle_barrier_certificate2(
    barrier_gain: float = 500,
    unsafe_barrier_gain: float = 1e6,
    safety_radius: float = 0.12,
    projection_distance: float = 0.05,
    magnitude_limit: float = 0.2,
) -> Filter:
    """As :func:`create_unicycle_barrier_certificate`, with
    :func:`create_single_integrator_barrier_certificate2` inside."""
    name = "create_unicycle_barrier_certificate2"
    _check_uni_params(name, barrier_gain, safety_radius, projection_distance, magnitude_limit)
    si = create_single_integrator_barrier_certificate2(
        barrier_gain=barrier_gain, unsafe_barrier_gain=unsafe_barrier_gain, safety_radius=safety_radius + projection_distance
    )
    return _unicycle(si, projection_distance, name)


def _diff_drive(
    disturbance: float,
    wheel_vel_limit: float,
    base_length: float,
    wheel_radius: float,
    projection_distance: float,
    barrier_gain: float,
    safety_radius: float,
    boundary_points: Array | None,
) -> Filter:
    """v1's robust certificate over wheel speeds: the projection point's
    barrier rows tightened by the worst of four wheel-speed disturbances,
    wheel limits as bounds, and ``|L (w - w_hat)|^2`` as the cost. The wall
    rows bound the projection point's velocity towards each wall (v1's own
    wall rows mix up the rows of its Jacobian; these follow the formula)."""
    D = np.array([[wheel_radius / 2, wheel_radius / 2], [-wheel_radius / base_length, wheel_radius / base_length]])
    L = np.array([[1.0, 0.0], [0.0, projection_distance]]) @ D
    disturb = np.array([[-disturbance, -disturbance, disturbance, disturbance], [-disturbance, disturbance, disturbance, -disturbance]])
    D_inv = np.linalg.inv(D)

    def robust_barriers(dxu: Array, x: Array, obstacles: Array = np.empty(0)) -> NDArray[np.float64]:
        N = dxu.shape[1]
        headings = np.vstack((np.cos(x[2, :]), np.sin(x[2, :])))
        points = x[:2, :] + projection_distance * headings
        # d p_i / d wheels_i: [cos, -d sin; sin, d cos] @ D.
        jac = [np.array([[headings[0, i], -projection_distance * headings[1, i]], [headings[1, i], projection_distance * headings[0, i]]]) @ D for i in range(N)]
        rows: list[np.ndarray] = []
        rhs: list[float] = []
        for i in range(N - 1):
            for j in range(i + 1, N):
                e = points[:, i] - points[:, j]
                h = float(e @ e) - safety_radius**2
                gi = 2 * e @ jac[i]
                gj = -2 * e @ jac[j]
                row = np.zeros(2 * N)
                row[2 * i : 2 * i + 2] = gi
                row[2 * j : 2 * j + 2] = gj
                rows.append(row)
                rhs.append(-barrier_gain * h**3 - np.min(gi @ disturb) - np.min(gj @ disturb))
        obs = np.asarray(obstacles, dtype=float)
        if obs.size:
            obs = obs.reshape(2, -1)
            for i in range(N):
                for k in range(obs.shape[1]):
                    e = points[:, i] - obs[:, k]
                    h = float(e @ e) - safety_radius**2
                    gi = 2 * e @ jac[i]
                    row = np.zeros(2 * N)
                    row[2 * i : 2 * i + 2] = gi
                    rows.append(row)
                    rhs.append(-barrier_gain * h**3 - np.min(gi @ disturb))
        if boundary_points is not None:
            bp = boundary_points
            for k in range(N):
                for axis, sign, wall in ((1, 1, bp[3]), (1, -1, bp[2]), (0, 1, bp[1]), (0, -1, bp[0])):
                    # -sign * (d p_axis) >= -0.4 gamma (sign * (wall - p) - r/2)^3
                    margin = sign * (wall - points[axis, k]) - safety_radius / 2
                    row = np.zeros(2 * N)
                    row[2 * k : 2 * k + 2] = -sign * jac[k][axis, :]
                    rows.append(row)
                    rhs.append(-0.4 * barrier_gain * margin**3)
        # Rows are  row . w >= rhs;  wheel bounds |w| <= limit.
        A_ge = np.vstack(rows + [-np.eye(2 * N), np.eye(2 * N)]) if rows else np.vstack([-np.eye(2 * N), np.eye(2 * N)])
        b_ge = np.concatenate([np.asarray(rhs), -wheel_vel_limit * np.ones(4 * N)])
        L_all = np.kron(np.eye(N), L)
        w_hat = (D_inv @ dxu).reshape(-1, order="F")
        H = 2 * L_all.T @ L_all
        f = -2 * L_all.T @ L_all @ w_hat
        status, w = Link.get().qp(H, f, -A_ge, -b_ge)
        if status != SOLVED:
            warnings.warn("create_unicycle_differential_drive_barrier_certificate: QP failed. Commanding zero velocities.")
            return np.zeros((2, N))
        return D @ np.reshape(w, (2, N), order="F")

    return robust_barriers


def create_unicycle_differential_drive_barrier_certificate(
    max_num_obstacle_points: int = 100,
    max_num_robots: int = 30,
    disturbance: float = 5,
    wheel_vel_limit: float = 12.5,
    base_length: float = 0.105,
    wheel_radius: float = 0.016,
    projection_distance: float = 0.05,
    barrier_gain: float = 150,
    safety_radius: float = 0.17,
) -> Filter:
    """v1's robust unicycle certificate over wheel speeds; returns
    ``f(dxu, x, obstacles=np.empty(0))`` (obstacles 2 x M points)."""
    return _diff_drive(disturbance, wheel_vel_limit, base_length, wheel_radius, projection_distance, barrier_gain, safety_radius, None)


def create_unicycle_differential_drive_barrier_certificate_with_boundary(
    max_num_obstacle_points: int = 100,
    max_num_robots: int = 30,
    disturbance: float = 5,
    wheel_vel_limit: float = 12.5,
    base_length: float = 0.105,
    wheel_radius: float = 0.016,
    projection_distance: float = 0.05,
    barrier_gain: float = 150,
    safety_radius: float = 0.17,
    boundary_points: Array = np.array([-1.6, 1.6, -1.0, 1.0]),
) -> Filter:
    """As :func:`create_unicycle_differential_drive_barrier_certificate`,
    keeping the projection points inside ``boundary_points``."""
    return _diff_drive(
        disturbance, wheel_vel_limit, base_length, wheel_radius, projection_distance, barrier_gain, safety_radius,
        np.asarray(boundary_points, dtype=float),
    )
