"""Position and pose controllers (classic API, V1; same in 5ec16db and 8f00bdc).

States are ``3 x N`` unicycle poses ``[x; y; theta]`` (m, m, rad) or ``2 x N``
points (m); commands ``2 x N`` ``[v; omega]`` (m/s, rad/s) or ``[x_dot; y_dot]``
(m/s). The namespace re-exports ``np`` and everything of
:mod:`transformations`, as the reference's star import does.
"""

from collections.abc import Callable as _Callable

import numpy as np

from rps._v1.transformations import *  # noqa: F401,F403  (the reference's namespace)
from rps._v1.transformations import _R, _check_number
from rps._v1.transformations import create_si_to_uni_dynamics as _si_to_uni_dynamics

_Controller = _Callable[[np.ndarray, np.ndarray], np.ndarray]


def _wrap(angle: np.ndarray) -> np.ndarray:
    return np.arctan2(np.sin(angle), np.cos(angle))


def create_si_position_controller(x_velocity_gain: float = 1, y_velocity_gain: float = 1,
                                  velocity_magnitude_limit: float = 0.15) -> _Controller:
    """Proportional go-to-point controller for single integrators.

    Args:
        x_velocity_gain: k_x (1/s, > 0, default 1).
        y_velocity_gain: k_y (1/s, > 0, default 1).
        velocity_magnitude_limit: outputs longer than this (m/s, >= 0, default
            0.15) are scaled by ``limit / norm``. (Its type check reports the
            type of ``y_velocity_gain``, as the reference's does.)

    Returns:
        ``si_position_controller(xi, positions) -> dxi``, all 2 x N (m, m/s).
    """
    where = "create_si_position_controller"
    _check_number(x_velocity_gain, where, "x linear velocity gain (x_velocity_gain)")
    _check_number(y_velocity_gain, where, "y linear velocity gain (y_velocity_gain)")
    assert isinstance(velocity_magnitude_limit, (int, float)), (
        f"In the function {where}, the velocity magnitude limit (y_velocity_gain) must be an integer or float. "
        f"{_R} type {type(y_velocity_gain).__name__!r}.")
    for value, what in ((x_velocity_gain, "x"), (y_velocity_gain, "y")):
        assert value > 0, (f"In the function {where}, the {what} linear velocity gain ({what}_velocity_gain) "
                           f"must be positive. {_R} {value!r}.")
    assert velocity_magnitude_limit >= 0, (f"In the function {where}, the velocity magnitude limit "
                                           f"(velocity_magnitude_limit) must not be negative. "
                                           f"{_R} {velocity_magnitude_limit!r}.")
    limit = velocity_magnitude_limit
    inner = f"In the si_position_controller function created by the {where} function"

    def si_position_controller(xi: np.ndarray, positions: np.ndarray) -> np.ndarray:
        assert isinstance(xi, np.ndarray), (f"{inner}, the single-integrator robot states (xi) must be a numpy "
                                            f"array. {_R} type {type(xi).__name__!r}.")
        assert isinstance(positions, np.ndarray), (f"{inner}, the robot goal points (positions) must be a numpy "
                                                   f"array. {_R} type {type(positions).__name__!r}.")
        assert xi.shape[0] == 2, (f"{inner}, the dimension of the single-integrator robot states (xi) must be 2 "
                                  f"([x;y]). {_R} dimension {xi.shape[0]!r}.")
        assert positions.shape[0] == 2, (f"{inner}, the dimension of the robot goal points (positions) must be 2 "
                                         f"([x_goal;y_goal]). {_R} dimension {positions.shape[0]!r}.")
        assert xi.shape[1] == positions.shape[1], (
            f"{inner}, the number of single-integrator robot states (xi) must be equal to the number of robot "
            f"goal points (positions). {_R} a single integrator current position input array of size "
            f"{xi.shape[0]!r} x {xi.shape[1]!r} and desired position array of size "
            f"{positions.shape[0]!r} x {positions.shape[1]!r}.")
        dxi = np.zeros((2, xi.shape[1]))
        dxi[0, :] = x_velocity_gain * (positions[0, :] - xi[0, :])
        dxi[1, :] = y_velocity_gain * (positions[1, :] - xi[1, :])
        norms = np.linalg.norm(dxi, axis=0)
        fast = norms > limit
        dxi[:, fast] *= limit / norms[fast]
        return dxi

    return si_position_controller


def create_clf_unicycle_position_controller(linear_velocity_gain: float = 0.8,
                                            angular_velocity_gain: float = 3) -> _Controller:
    """Go-to-point for unicycles from a control Lyapunov function.

    With ``rho`` the distance to the goal and ``phi`` its bearing minus the
    heading: ``v = k_v rho cos(phi)``, ``omega = k_w rho sin(phi)``.

    Args:
        linear_velocity_gain: k_v (>= 0, default 0.8).
        angular_velocity_gain: k_w (>= 0, default 3).

    Returns:
        ``position_uni_clf_controller(states, positions) -> dxu``: ``states``
        3 x N, ``positions`` 2 x N (m), ``dxu`` 2 x N.
    """
    where = "create_clf_unicycle_position_controller"
    _check_number(linear_velocity_gain, where, "linear velocity gain (linear_velocity_gain)")
    _check_number(angular_velocity_gain, where, "angular velocity gain (angular_velocity_gain)")
    for value, what in ((linear_velocity_gain, "linear"), (angular_velocity_gain, "angular")):
        assert value >= 0, (f"In the function {where}, the {what} velocity gain ({what}_velocity_gain) must be "
                            f"greater than or equal to zero. {_R} {value!r}.")
    inner = f"In the function created by the {where} function"

    def position_uni_clf_controller(states: np.ndarray, positions: np.ndarray) -> np.ndarray:
        assert isinstance(states, np.ndarray), (f"{inner}, the single-integrator robot states (xi) must be a numpy "
                                                f"array. {_R} type {type(states).__name__!r}.")
        assert isinstance(positions, np.ndarray), (f"{inner}, the robot goal points (positions) must be a numpy "
                                                   f"array. {_R} type {type(positions).__name__!r}.")
        assert states.shape[0] == 3, (f"{inner}, the dimension of the unicycle robot states (states) must be 3 "
                                      f"([x;y;theta]). {_R} dimension {states.shape[0]!r}.")
        assert positions.shape[0] == 2, (f"{inner}, the dimension of the robot goal positions (positions) must be "
                                         f"2 ([x_goal;y_goal]). {_R} dimension {positions.shape[0]!r}.")
        assert states.shape[1] == positions.shape[1], (
            f"{inner}, the number of unicycle robot states (states) must be equal to the number of robot goal "
            f"positions (positions). {_R} a current robot pose input array (states) of size {states.shape[0]!r} "
            f"states {states.shape[1]!r} and desired position array (positions) of size "
            f"{positions.shape[0]!r} states {positions.shape[1]!r}.")
        error = positions - states[:2, :]
        bearing = np.arctan2(error[1, :], error[0, :]) - states[2, :]
        distance = np.linalg.norm(error, axis=0)
        dxu = np.zeros((2, states.shape[1]))
        dxu[0, :] = linear_velocity_gain * distance * np.cos(bearing)
        dxu[1, :] = angular_velocity_gain * distance * np.sin(bearing)
        return dxu

    return position_uni_clf_controller


def create_clf_unicycle_pose_controller(approach_angle_gain: float = 1, desired_angle_gain: float = 2.7,
                                        rotation_error_gain: float = 1) -> _Controller:
    """Pose controller from a control Lyapunov function (no wheel-speed cap).

    In the goal's frame, with ``e`` the distance, ``theta`` the goal's bearing
    and ``alpha = wrap(theta - (heading - goal_heading))``: ``v = gamma e
    cos(alpha)``, ``omega = k alpha + gamma (cos(alpha) sin(alpha) / alpha)
    (alpha + h theta)``. As in the reference, ``alpha == 0`` exactly (e.g. a
    robot exactly on its goal pose) gives a NaN omega (0/0, with numpy's
    RuntimeWarning). No argument checks.

    Args:
        approach_angle_gain: gamma (default 1).
        desired_angle_gain: k (default 2.7).
        rotation_error_gain: h (default 1).

    Returns:
        ``pose_uni_clf_controller(states, poses) -> dxu``: 3 x N each in
        (extra goal columns ignored), 2 x N out.
    """
    gamma, k, h = approach_angle_gain, desired_angle_gain, rotation_error_gain

    def pose_uni_clf_controller(states: np.ndarray, poses: np.ndarray) -> np.ndarray:
        n = states.shape[1]
        goals = poses[:, :n]
        dx, dy = goals[0, :] - states[0, :], goals[1, :] - states[1, :]
        c, s = np.cos(-goals[2, :]), np.sin(-goals[2, :])
        # The error in the goal's frame, summed from +0 as the reference's dot
        # product is: atan2 of a -0.0 would turn theta (and alpha) by pi.
        ex, ey = c * dx + -s * dy + 0.0, s * dx + c * dy + 0.0
        e = np.sqrt(ex * ex + ey * ey)
        theta = np.arctan2(ey, ex)
        alpha = _wrap(theta - (states[2, :] - goals[2, :]))
        ca, sa = np.cos(alpha), np.sin(alpha)
        dxu = np.zeros((2, n))
        dxu[0, :] = gamma * e * ca
        dxu[1, :] = k * alpha + gamma * ((ca * sa) / alpha) * (alpha + h * theta)
        return dxu

    return pose_uni_clf_controller


def create_hybrid_unicycle_pose_controller(
    linear_velocity_gain: float = 1,
    angular_velocity_gain: float = 2,
    velocity_magnitude_limit: float = 0.15,
    angular_velocity_limit: float = np.pi,
    position_error: float = 0.05,
    position_epsilon: float = 0.03,
    rotation_error: float = 0.05,
) -> _Callable[..., np.ndarray]:
    """Drive straight to the point, then turn on the spot (no memory between calls).

    Per robot: if distance > ``position_error - position_epsilon`` (m; defaults
    0.05 and 0.03) and its approach flag is set, the goal offset clamped to
    ``velocity_magnitude_limit`` (m/s, default 0.15) goes through V1's
    :func:`create_si_to_uni_dynamics` (``linear_velocity_gain`` 1,
    ``angular_velocity_limit`` pi rad/s); elif the wrapped heading error
    exceeds ``rotation_error`` (rad, default 0.05): ``[0; k_w * error]``
    (``angular_velocity_gain`` k_w, default 2); else ``[0; 0]``.

    The flags start at ones on every call unless ``approach_state`` (a 2-D
    array with N columns) is passed; they are not returned. Reproduced from the
    reference: a turning robot farther than ``position_error`` replaces the
    flags by the int 1, so a later robot that needs them raises TypeError
    (unreachable with the defaults, as ``position_epsilon >= 0``).

    Returns:
        ``pose_uni_hybrid_controller(states, poses, approach_state=np.empty([0, 0]))
        -> dxu``: 3 x N in, 2 x N out.
    """
    si_to_uni_dyn = _si_to_uni_dynamics(linear_velocity_gain=linear_velocity_gain,
                                        angular_velocity_limit=angular_velocity_limit)

    def pose_uni_hybrid_controller(states: np.ndarray, poses: np.ndarray,
                                   approach_state: np.ndarray = np.empty([0, 0])) -> np.ndarray:
        n = states.shape[1]
        if approach_state.shape[1] != n:
            approach_state = np.ones(n)
        heading_error = _wrap(poses[2, :n] - states[2, :])
        offset = poses[:2, :n] - states[:2, :]
        distance = np.sqrt(offset[0, :] * offset[0, :] + offset[1, :] * offset[1, :])
        far = distance > velocity_magnitude_limit
        offset[:, far] = velocity_magnitude_limit * offset[:, far] / distance[far]
        drive = si_to_uni_dyn(offset, states)
        dxu = np.zeros((2, n))
        for i in range(n):  # the flags may change under the loop (see above), so robot by robot
            if distance[i] > position_error - position_epsilon and approach_state[i]:
                dxu[:, i] = drive[:, i]
            elif np.absolute(heading_error[i]) > rotation_error:
                approach_state[i] = 0
                if distance[i] > position_error:
                    approach_state = 1  # sic
                dxu[1, i] = angular_velocity_gain * heading_error[i]
        return dxu

    return pose_uni_hybrid_controller
