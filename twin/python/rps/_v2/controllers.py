"""Position and pose controllers (API generation V2).

States are ``3 x N`` unicycle poses ``[x; y; theta]`` (m, m, rad) or ``2 x N``
points (m); commands are ``2 x N`` ``[v; omega]`` (m/s, rad/s) or ``[x_dot;
y_dot]`` (m/s). As in the testbed's module, the namespace re-exports ``np``
and everything of :mod:`transformations` (the reference star-imports it).
"""

from collections.abc import Callable as _Callable

import numpy as np

from rps._v2.transformations import *  # noqa: F401,F403  (the reference's namespace)
from rps._v2.transformations import _dot, _wrap, create_si_to_uni_dynamics as _si_to_uni_dynamics
from rps._v2.transformations import create_si_to_uni_mapping as _si_to_uni_mapping

_Controller = _Callable[[np.ndarray, np.ndarray], np.ndarray]


def _check_states_goals(states: np.ndarray, goals: np.ndarray, state_rows: int, goal_rows: int) -> int:
    n = states.shape[1]
    assert states.shape[0] == state_rows, f"states must be {state_rows}xN."
    assert goals.shape[0] == goal_rows, f"poses must be {goal_rows}xN."
    assert goals.shape[1] == n, "states and poses must have the same number of columns."
    return n


def create_si_position_controller(
    x_velocity_gain: float = 0.8,
    y_velocity_gain: float = 0.8,
    velocity_magnitude_limit: float = 0.15,
) -> _Controller:
    """Proportional go-to-point controller for single integrators.

    Args:
        x_velocity_gain: k_x (1/s, default 0.8, > 0).
        y_velocity_gain: k_y (1/s, default 0.8, > 0).
        velocity_magnitude_limit: cap on each output's norm (m/s, default 0.15, >= 0);
            longer vectors are rescaled to it, direction kept.

    Returns:
        ``controller(states, poses) -> dxi``: ``states`` and ``poses`` 2 x N (m),
        ``dxi = diag(k_x, k_y) (poses - states)`` 2 x N (m/s), clamped.
    """
    assert isinstance(x_velocity_gain, (int, float)) and x_velocity_gain > 0, \
        "x_velocity_gain must be a positive number."
    assert isinstance(y_velocity_gain, (int, float)) and y_velocity_gain > 0, \
        "y_velocity_gain must be a positive number."
    assert isinstance(velocity_magnitude_limit, (int, float)) and velocity_magnitude_limit >= 0, \
        "velocity_magnitude_limit must be non-negative."
    gains = np.array([[x_velocity_gain], [y_velocity_gain]])  # dtype as np.diag of the gains
    limit = velocity_magnitude_limit

    def controller(states: np.ndarray, poses: np.ndarray) -> np.ndarray:
        _check_states_goals(states, poses, 2, 2)
        dxi = gains * (poses - states)
        norms = np.linalg.norm(dxi, axis=0)
        fast = norms > limit
        dxi[:, fast] = limit * dxi[:, fast] / norms[fast]
        return dxi

    return controller


def create_uni_position_controller(
    x_velocity_gain: float = 0.8,
    y_velocity_gain: float = 0.8,
    velocity_magnitude_limit: float = 0.15,
    projection_distance: float = 0.03,
) -> _Controller:
    """Go-to-point for unicycles: the SI controller applied to a point ahead.

    The point ``projection_distance`` ahead of each robot is driven by
    :func:`create_si_position_controller` (same gains and limit, defaults
    0.8, 0.8, 0.15 m/s) and mapped back with :func:`create_si_to_uni_mapping`
    (``projection_distance`` m, default 0.03).

    Returns:
        ``controller(states, poses) -> dxu``: ``states`` 3 x N, ``poses`` 2 x N
        goal points (m), ``dxu`` 2 x N ``[v; omega]``.
    """
    si_controller = create_si_position_controller(
        x_velocity_gain=x_velocity_gain, y_velocity_gain=y_velocity_gain,
        velocity_magnitude_limit=velocity_magnitude_limit)
    si_to_uni, uni_to_si = _si_to_uni_mapping(projection_distance=projection_distance)

    def controller(states: np.ndarray, poses: np.ndarray) -> np.ndarray:
        assert states.shape[0] == 3, "states must be 3xN."
        assert poses.shape[0] == 2, "poses must be 2xN."
        assert poses.shape[1] == states.shape[1], "states and poses must have the same number of columns."
        return si_to_uni(si_controller(uni_to_si(states), poses), states)

    return controller


def create_pose_controller_clf(
    approach_angle_gain: float = 1,
    desired_angle_gain: float = 2.7,
    rotation_error_gain: float = 1,
    wheel_velocity_limit: float = 10.0,
    wheel_radius: float = 0.016,
    base_length: float = 0.105,
) -> _Controller:
    """Control-Lyapunov-function pose controller with a wheel-speed cap.

    In the goal's frame, with ``e`` the distance to the goal, ``theta`` the
    bearing of the goal and ``alpha = wrap(theta - (heading - goal_heading))``:
    ``v = gamma e cos(alpha)`` and ``omega = k alpha + gamma cos(alpha)
    sinc(alpha) (alpha + h theta)`` (sinc taken as 1 where |alpha| < 1e-6).
    A command whose wheel speeds (differential drive, radius r, axle L) exceed
    the limit is scaled down as a whole to meet it.

    Args:
        approach_angle_gain: gamma (default 1).
        desired_angle_gain: k (default 2.7).
        rotation_error_gain: h (default 1).
        wheel_velocity_limit: rad/s (default 10.0).
        wheel_radius: r (m, default 0.016).
        base_length: L (m, default 0.105).

    Returns:
        ``controller(states, poses) -> dxu``, all 3 x N poses in, 2 x N out.
    """
    gamma, k, h = approach_angle_gain, desired_angle_gain, rotation_error_gain
    drive = np.array([[wheel_radius / 2, wheel_radius / 2],
                      [-wheel_radius / base_length, wheel_radius / base_length]])
    to_wheels = np.linalg.inv(drive)

    def controller(states: np.ndarray, poses: np.ndarray) -> np.ndarray:
        _check_states_goals(states, poses, 3, 3)
        dx, dy = poses[0, :] - states[0, :], poses[1, :] - states[1, :]
        c, s = np.cos(-poses[2, :]), np.sin(-poses[2, :])
        ex, ey = _dot(c, dx, -s, dy), _dot(s, dx, c, dy)  # the error in the goal's frame (never -0.0)
        e = np.sqrt(ex * ex + ey * ey)
        theta = np.arctan2(ey, ex)
        alpha = _wrap(theta - (states[2, :] - poses[2, :]))
        ca, sa = np.cos(alpha), np.sin(alpha)
        small = np.abs(alpha) < 1e-6
        sinc = np.divide(sa, alpha, out=np.ones_like(alpha), where=~small)
        dxu = np.zeros((2, states.shape[1]))
        dxu[0, :] = gamma * e * ca
        dxu[1, :] = k * alpha + gamma * (ca * sinc) * (alpha + h * theta)
        peak = np.max(np.abs(to_wheels @ dxu), axis=0)
        over = peak > wheel_velocity_limit
        dxu[:, over] = dxu[:, over] * (wheel_velocity_limit / peak[over])
        return dxu

    return controller


def create_pose_controller_hybrid(
    linear_velocity_gain: float = 0.8,
    angular_velocity_limit: float = np.pi,
    velocity_magnitude_limit: float = 0.15,
    position_error: float = 0.03,
    position_epsilon: float = 0.01,
    rotation_error: float = 0.05,
) -> _Callable[..., np.ndarray | tuple[np.ndarray, np.ndarray]]:
    """Two-phase pose controller: drive to the point, then turn on the spot.

    Per robot, with ``approach`` its phase flag (initially 1):

    * APPROACH while ``approach`` and distance > ``position_error -
      position_epsilon``: the goal offset, clamped to ``velocity_magnitude_limit``
      (m/s, default 0.15), goes through :func:`create_si_to_uni_dynamics`
      (``linear_velocity_gain`` default 0.8, ``angular_velocity_limit`` rad/s
      default pi).
    * ROTATE, else while the wrapped heading error exceeds ``rotation_error``
      (rad, default 0.05): ``[0; 2 * error]``, and ``approach`` becomes
      ``distance > position_error`` (m, default 0.03).
    * otherwise ``[0; 0]`` (``approach`` unchanged).

    The flags live in the returned function (reset to ones whenever N changes).

    Returns:
        ``controller(states, poses, in_approach_state=None)``: 3 x N poses in,
        ``dxu`` 2 x N out; with ``in_approach_state`` (length N, updated in
        place) it uses those flags instead and returns ``(dxu, in_approach_state)``.
    """
    si_to_uni = _si_to_uni_dynamics(linear_velocity_gain=linear_velocity_gain,
                                    angular_velocity_limit=angular_velocity_limit)
    memory = {"approach": np.array([])}

    def controller(states: np.ndarray, poses: np.ndarray,
                   in_approach_state: np.ndarray | None = None) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        n = states.shape[1]
        if in_approach_state is not None:
            approach = in_approach_state
        else:
            if memory["approach"].shape[0] != n:
                memory["approach"] = np.ones(n)
            approach = memory["approach"]
        offset = poses[:2, :] - states[:2, :]
        distance = np.linalg.norm(offset, axis=0)
        heading_error = _wrap(poses[2, :] - states[2, :])
        flags = np.asarray(approach) != 0
        driving = flags & (distance > position_error - position_epsilon)
        turning = ~driving & (np.abs(heading_error) > rotation_error)
        dxu = np.zeros((2, n))
        if np.any(driving):
            step = offset[:, driving]
            far = distance[driving] > velocity_magnitude_limit
            step[:, far] = velocity_magnitude_limit * step[:, far] / distance[driving][far]
            dxu[:, driving] = si_to_uni(step, states[:, driving])
        dxu[1, turning] = 2 * heading_error[turning]
        if isinstance(approach, np.ndarray):
            approach[turning] = distance[turning] > position_error
        else:  # a list of flags, updated in place like an array
            for i in np.flatnonzero(turning):
                approach[i] = 1 if distance[i] > position_error else 0
        if in_approach_state is not None:
            return dxu, approach
        return dxu

    return controller


def _parking(controller: _Controller, position_error: float, rotation_error: float) -> _Controller:
    """Wrap a pose controller so robots within both tolerances get zeros."""

    def parked(states: np.ndarray, poses: np.ndarray) -> np.ndarray:
        dxu = controller(states, poses)
        near = np.linalg.norm(states[:2, :] - poses[:2, :], axis=0) < position_error
        aligned = np.abs(_wrap(states[2, :] - poses[2, :])) < rotation_error
        dxu[:, near & aligned] = 0
        return dxu

    return parked


def create_pose_parking_controller_clf(
    approach_angle_gain: float = 1,
    desired_angle_gain: float = 2.7,
    rotation_error_gain: float = 1,
    wheel_velocity_limit: float = 10.0,
    wheel_radius: float = 0.016,
    base_length: float = 0.105,
    position_error: float = 0.05,
    rotation_error: float = 0.2,
) -> _Controller:
    """:func:`create_pose_controller_clf` that outputs zeros for parked robots.

    A robot is parked when its distance to the goal is < ``position_error``
    (m, default 0.05) and its wrapped heading error < ``rotation_error``
    (rad, default 0.2). Other arguments as in the CLF controller.

    Returns:
        ``controller(states, poses) -> dxu`` (3 x N in, 2 x N out).
    """
    clf = create_pose_controller_clf(
        approach_angle_gain=approach_angle_gain, desired_angle_gain=desired_angle_gain,
        rotation_error_gain=rotation_error_gain, wheel_velocity_limit=wheel_velocity_limit,
        wheel_radius=wheel_radius, base_length=base_length)
    return _parking(clf, position_error, rotation_error)


def create_pose_parking_controller_hybrid(
    linear_velocity_gain: float = 0.8,
    angular_velocity_limit: float = np.pi,
    velocity_magnitude_limit: float = 0.15,
    position_error: float = 0.05,
    position_epsilon: float = 0.01,
    rotation_error: float = 0.2,
) -> _Controller:
    """:func:`create_pose_controller_hybrid` that outputs zeros for parked robots.

    The tolerances (``position_error`` m, default 0.05; ``rotation_error`` rad,
    default 0.2) are both passed to the hybrid controller and used for the
    parked test (strict ``<``). The hybrid's phase flags are kept inside.

    Returns:
        ``controller(states, poses) -> dxu`` (3 x N in, 2 x N out).
    """
    hybrid = create_pose_controller_hybrid(
        linear_velocity_gain=linear_velocity_gain, angular_velocity_limit=angular_velocity_limit,
        velocity_magnitude_limit=velocity_magnitude_limit, position_error=position_error,
        position_epsilon=position_epsilon, rotation_error=rotation_error)
    return _parking(hybrid, position_error, rotation_error)
