"""Initial conditions, convergence checks and plotting helpers (classic API, V1).

Follows the reference at 8f00bdc. Its namespace under ``from ... import *``
is ``np``, ``NDArray``, ``plt`` and the functions below (5ec16db had no
``NDArray``, :func:`rotation_matrix` or :func:`calculate_global_distance_points`,
and its :func:`at_position` always failed with NameError on an unknown
``poses``). Poses are ``3 x N`` ``[x; y; theta]`` (m, m, rad).
"""

from typing import Any as _Any

import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import NDArray

_R = "Recieved"  # sic
_GIC = "In the function generate_initial_conditions"


def _check_type(value: object, types: type | tuple[type, ...], message: str) -> None:
    assert isinstance(value, types), f"{message} {_R} type {type(value).__name__!r}."


def generate_initial_conditions(N: int, spacing: float = 0.3, width: float = 3,
                                height: float = 1.8) -> NDArray[np.floating]:
    """``N`` random poses (3 x N float64), positions at least ``spacing`` apart.

    Candidates are uniform in the ``width x height`` rectangle centred on the
    origin (m; defaults 3 x 1.8, ``spacing`` 0.3 m), two ``np.random.rand()``
    draws each (x then y), kept if no closer than ``spacing`` to every kept one;
    at most 200 candidates, else RuntimeError. ValueError first if ``N >
    int(width height / spacing^2)``. Headings are ``np.random.uniform(-pi, pi, N)``.
    """
    _check_type(N, int, f"{_GIC}, the number of robots (N) to generate intial conditions for must be an integer.")
    _check_type(spacing, (float, int),
                f"{_GIC}, the minimum spacing between robots (spacing) must be an integer or float.")
    _check_type(width, (float, int),
                f"{_GIC}, the width of the area to place robots randomly (width) must be an integer or float.")
    _check_type(height, (float, int),  # sic: "(width)"
                f"{_GIC}, the height of the area to place robots randomly (width) must be an integer or float.")
    assert N > 0, (f"{_GIC}, the number of robots to generate initial conditions for (N) must be positive. "
                   f"{_R} {N!r}.")
    assert spacing > 0, f"{_GIC}, the spacing between robots (spacing) must be positive. {_R} {spacing!r}."
    assert width > 0, (f"{_GIC}, the width of the area to initialize robots randomly (width) must be positive. "
                       f"{_R} {width!r}.")
    assert height > 0, (f"{_GIC}, the height of the area to initialize robots randomly (height) must be "
                        f"positive. {_R} {height!r}.")
    most = int((width * height) / (spacing ** 2))
    if N > most:
        raise ValueError(f"{_GIC}, Cannot fit {N} points with spacing {spacing} in a {width}m x {height}m area. "
                         f"Max possible (approx): {most}.")
    points = np.empty((N, 2))
    count = 0
    for _ in range(200):
        if count == N:
            break
        candidate = (np.random.rand(2) - 0.5) * (width, height)
        if count == 0 or np.all(np.linalg.norm(points[:count] - candidate, axis=1) >= spacing):
            points[count] = candidate
            count += 1
    if count < N:
        raise RuntimeError("Could not generate enough points with the given spacing. Try reducing N or spacing.")
    poses = np.zeros((3, N))
    poses[0:2, :] = points.T
    poses[2, :] = np.random.uniform(-np.pi, np.pi, N)
    return poses


def at_pose(states: np.ndarray, poses: np.ndarray, position_error: float = 0.05,
            rotation_error: float = 0.2) -> tuple[np.ndarray]:
    """Which robots are within ``position_error`` (m, default 0.05) and ``rotation_error``
    (rad, wrapped, default 0.2) of their poses; both inclusive.

    Args:
        states, poses: 3 x N arrays of the same shape.

    Returns:
        ``np.nonzero(mask)``: a 1-tuple holding the int64 indices.
    """
    where = "In the at_pose function"
    _check_type(states, np.ndarray, f"{where}, the robot current state argument (states) must be a numpy ndarray.")
    _check_type(poses, np.ndarray, f"{where}, the checked pose argument (poses) must be a numpy ndarray.")
    _check_type(position_error, (float, int),
                f"{where}, the allowable position error argument (position_error) must be an integer or float.")
    _check_type(rotation_error, (float, int),
                f"{where}, the allowable angular error argument (rotation_error) must be an integer or float.")
    assert states.shape[0] == 3, (f"{where}, the dimension of the state of each robot must be 3 ([x;y;theta]). "
                                  f"{_R} {states.shape[0]!r}.")
    assert poses.shape[0] == 3, (f"{where}, the dimension of the checked pose of each robot must be 3 "
                                 f"([x;y;theta]). {_R} {poses.shape[0]!r}.")
    assert states.shape == poses.shape, (
        f"{where}, the robot current state and checked pose inputs must be the same size (3xN, where N is the "
        f"number of robots being checked). {_R} a state array of size {states.shape[0]!r} x {states.shape[1]!r} "
        f"and checked pose array of size {poses.shape[0]!r} x {poses.shape[1]!r}.")
    turn = states[2, :] - poses[2, :]
    turn = np.abs(np.arctan2(np.sin(turn), np.cos(turn)))
    miss = np.linalg.norm(states[:2, :] - poses[:2, :], 2, 0)
    return np.nonzero((turn <= rotation_error) & (miss <= position_error))


def at_position(states: np.ndarray, points: np.ndarray, position_error: float = 0.02) -> tuple[np.ndarray]:
    """Which robots are within ``position_error`` (m, inclusive, default 0.02) of their points.

    Args:
        states: 3 x N poses; points: 2 x N goal points (m).

    Returns:
        ``np.nonzero(mask)``: a 1-tuple holding the int64 indices. (In 5ec16db
        the size check named an undefined ``poses``, so every call raised NameError.)
    """
    where = "In the at_position function"
    _check_type(states, np.ndarray, f"{where}, the robot current state argument (states) must be a numpy ndarray.")
    _check_type(points, np.ndarray, f"{where}, the desired pose argument (poses) must be a numpy ndarray.")
    _check_type(position_error, (float, int),
                f"{where}, the allowable position error argument (position_error) must be an integer or float.")
    assert states.shape[0] == 3, (f"{where}, the dimension of the state of each robot (states) must be 3. "
                                  f"{_R} {states.shape[0]!r}.")
    assert points.shape[0] == 2, (f"{where}, the dimension of the checked position for each robot (points) must "
                                  f"be 2. {_R} {points.shape[0]!r}.")
    assert states.shape[1] == points.shape[1], (
        f"{where}, the number of checked points (points) must match the number of robot states provided (states). "
        f"{_R} a state array of size {states.shape[0]!r} x {states.shape[1]!r} and desired pose array of size "
        f"{points.shape[0]!r} x {points.shape[1]!r}.")
    return np.nonzero(np.linalg.norm(states[:2, :] - points, 2, 0) <= position_error)


def rotation_matrix(theta: NDArray[np.floating]) -> NDArray[np.floating]:
    """Homogeneous planar rotations, N x 3 x 3 float64, one per element of ``theta`` (rad).

    ``theta`` must be a numpy array (any shape, taken in C order); note the
    batch axis comes first here, unlike V2's 3 x 3 x N. (Added in 8f00bdc;
    5ec16db has no such function.)
    """
    angles = np.reshape(theta, (theta.size,))
    c, s = np.cos(angles), np.sin(angles)
    rotations = np.zeros((angles.size, 3, 3))
    rotations[:, 0, 0], rotations[:, 0, 1] = c, -s
    rotations[:, 1, 0], rotations[:, 1, 1] = s, c
    rotations[:, 2, 2] = 1
    return rotations


def determine_marker_size(robotarium_instance: _Any, marker_size_meters: float) -> float:
    """Scatter marker size (points^2) for a marker ``marker_size_meters`` (m) across.

    As in the reference: the display x (pixels) of the data point
    ``(boundaries[2], boundaries[3])`` = (3.2, 2), from ``robotarium_instance.axes.transData``,
    times ``marker_size_meters / boundaries[2]``, squared.
    """
    bounds = robotarium_instance.boundaries
    pixels = robotarium_instance.axes.transData.transform(np.array([[bounds[2]], [bounds[3]]]))
    return (pixels[0, 0] * (marker_size_meters / bounds[2])) ** 2.


def determine_font_size(robotarium_instance: _Any, font_height_meters: float) -> float:
    """Font size for text ``font_height_meters`` (m) tall.

    The axes' window-extent height (pixels) divided by ``boundaries[2]`` (the
    arena *width*, 3.2 m, as in the reference, not its height), times
    ``font_height_meters``.
    """
    y1, y2 = robotarium_instance.axes.get_window_extent().get_points()[:, 1]
    return ((y2 - y1) / robotarium_instance.boundaries[2]) * font_height_meters


def calculate_global_distance_points(robotarium_instance: _Any, poses: NDArray[np.floating],
                                     distances: NDArray[np.floating]) -> NDArray[np.floating]:
    """World coordinates of the points the distance sensors see (8f00bdc only).

    Args:
        robotarium_instance: provides ``distance_sensors_orientation`` (3 x S,
            body frame ``[x; y; heading]``, m and rad).
        poses: 3 x N robot poses.
        distances: S x N readings (m); negative ones (-1: nothing seen) give NaN.

    Returns:
        2 x S x N float64 (the reference's docstring says 3 x 7 x N; it returns 2 x S x N).
    """
    sensors = robotarium_instance.distance_sensors_orientation
    reach = distances.astype(float).copy()
    reach[reach < 0] = np.nan
    c, s = np.cos(poses[2, :])[:, None], np.sin(poses[2, :])[:, None]         # N x 1
    origin_x = poses[0, :, None] + (c * sensors[0, :] + -s * sensors[1, :])   # N x S
    origin_y = poses[1, :, None] + (s * sensors[0, :] + c * sensors[1, :])
    heading = poses[2, :, None] + sensors[2, :]
    ends = np.stack((origin_x + reach.T * np.cos(heading), origin_y + reach.T * np.sin(heading)))
    return ends.transpose(0, 2, 1).copy()
