"""Pose generators, convergence checks and small helpers (API generation V2).

Poses are ``3 x N`` ``[x; y; theta]`` (m, m, rad), positions ``2 x N`` (m).
The random generators draw from numpy's global RNG (``np.random.rand``) and,
for the charger slots, from Python's :mod:`random` (``random.sample``), exactly
as the testbed's simulator does. As there, ``from rps.utilities.misc import *``
brings ``np``, ``NDArray``, ``datetime`` (the class), ``random`` and
``ARobotarium`` along with the functions below (no ``plt`` in this generation).
"""

import random
from collections.abc import Callable as _Callable
from datetime import datetime

import numpy as np
from numpy.typing import NDArray

_CHARGER_COLUMNS = 11


def determine_font_size(robotarium_instance: "ARobotarium", font_height_meters: float) -> float:
    """Font size for text ``font_height_meters`` (m) tall on the robot's figure.

    Draws ``robotarium_instance._fig`` once, then returns the figure height in
    pixels (inches x dpi) times ``font_height_meters / (BOUNDARIES[3] -
    BOUNDARIES[2])`` (the arena height, 2 m). The value is in pixels, used as
    points, as the testbed's simulator does.
    """
    fig = robotarium_instance._fig
    fig.canvas.draw()
    height_px = fig.get_size_inches()[1] * fig.dpi
    bounds = robotarium_instance.BOUNDARIES
    return height_px * (font_height_meters / (bounds[3] - bounds[2]))


def generate_initial_poses(N: int, width: float = 3.0, height: float = 1.0) -> NDArray[np.floating]:
    """``N`` distinct charger slots, drawn with ``random.sample``: a 3 x N float64 array.

    The 22 slots are 11 columns ``x = linspace(-width/2, width/2, 11)`` (m,
    ``width`` default 3.0) by the rows ``y = -height/2`` (heading pi/2, facing
    the arena) and ``y = +height/2`` (heading -pi/2), ``height`` default 1.0 m;
    slot ``2 k + r`` is column ``k``, row ``r``. ``N > 22`` raises ValueError
    (``random.sample``); ``N = 0`` gives an empty array of shape (0,).
    """
    xs = np.linspace(-width / 2, width / 2, _CHARGER_COLUMNS, endpoint=True)
    ys = np.array([-height / 2, height / 2])
    slots = np.empty((3, 2 * _CHARGER_COLUMNS))
    slots[0, :] = np.repeat(xs, 2)
    slots[1, :] = np.tile(ys, _CHARGER_COLUMNS)
    slots[2, :] = np.where(slots[1, :] < 0, np.pi / 2, -np.pi / 2)
    chosen = random.sample(range(slots.shape[1]), N)
    if not chosen:
        return np.array([])
    return slots[:, chosen]


def _check_area(N: int, spacing: float, width: float, height: float, what: str) -> None:
    assert isinstance(N, int) and N > 0, "N must be a positive integer."
    assert spacing > 0, "spacing must be positive."
    assert width > 0 and height > 0, "width and height must be positive."
    most = int(np.floor((width * height) / (spacing ** 2)))
    assert N <= most, (f"Cannot fit {N} {what} with spacing {spacing:.2f} m into a "
                       f"{width:.2f} x {height:.2f} m area. Approximate maximum: {most}.")


def _spaced_points(N: int, spacing: float, width: float, height: float, what: str,
                   hint: str) -> NDArray[np.floating]:
    """Rejection sampling, 10000 candidates at most: 2 x N points (m)."""
    points = np.empty((N, 2))
    count = 0
    for _ in range(10000):
        if count == N:
            break
        candidate = (np.random.rand(2) - 0.5) * (width, height)
        if count == 0 or np.all(np.linalg.norm(points[:count] - candidate, axis=1) >= spacing):
            points[count] = candidate
            count += 1
    assert count == N, (f"Could not place {N} {what} with spacing {spacing:.2f} m after "
                        f"10000 attempts. Try reducing N or {hint}.")
    return points.T.copy()


def generate_random_poses(N: int, spacing: float = 0.5, width: float = 3.0,
                          height: float = 1.8) -> NDArray[np.floating]:
    """``N`` random poses (3 x N float64), positions at least ``spacing`` apart.

    Positions are uniform in the ``width x height`` rectangle centred on the
    origin (m; defaults 3.0 x 1.8, ``spacing`` 0.5): each candidate takes two
    ``np.random.rand()`` draws (x then y) and is kept if no closer than
    ``spacing`` to every kept one, for at most 10000 candidates (AssertionError
    otherwise). Then headings ``np.random.rand(N) * 2 pi - pi`` (rad). Asserts
    ``N`` a positive int and ``N <= floor(width height / spacing^2)``.
    """
    _check_area(N, spacing, width, height, "poses")
    poses = np.zeros((3, N))
    poses[:2, :] = _spaced_points(N, spacing, width, height, "poses", "Spacing")
    poses[2, :] = np.random.rand(N) * 2 * np.pi - np.pi
    return poses


def generate_random_positions(N: int, spacing: float = 0.5, width: float = 3.0,
                              height: float = 1.8) -> NDArray[np.floating]:
    """``N`` random positions (2 x N float64): :func:`generate_random_poses` without headings.

    Same draws and checks (defaults ``spacing`` 0.5 m, ``width`` 3.0 m,
    ``height`` 1.8 m), no heading draw.
    """
    _check_area(N, spacing, width, height, "positions")
    return _spaced_points(N, spacing, width, height, "positions", "spacing")


def create_at_pose(position_error: float = 0.05,
                   rotation_error: float = 0.2) -> _Callable[[np.ndarray, np.ndarray], tuple[bool, np.ndarray]]:
    """Convergence test on poses.

    Returns:
        ``check(states, poses) -> (all_done, mask)``: 3 x N each; ``mask`` (bool,
        length N) is distance <= ``position_error`` (m, default 0.05) and
        |wrapped heading error| <= ``rotation_error`` (rad, default 0.2);
        ``all_done`` a Python bool (True for N = 0).
    """

    def check(states: np.ndarray, poses: np.ndarray) -> tuple[bool, np.ndarray]:
        n = states.shape[1]
        assert states.shape[0] == 3, f"states must be 3xN. Got {states.shape[0]}x{states.shape[1]}."
        assert poses.shape[0] == 3, f"poses must be 3xN. Got {poses.shape[0]}x{poses.shape[1]}."
        assert poses.shape[1] == n, \
            f"states and poses must have the same number of columns ({n} vs {poses.shape[1]})."
        near = np.linalg.norm(states[:2, :] - poses[:2, :], axis=0) <= position_error
        turn = states[2, :] - poses[2, :]
        aligned = np.abs(np.arctan2(np.sin(turn), np.cos(turn))) <= rotation_error
        mask = near & aligned
        return bool(np.all(mask)), mask

    return check


def create_at_position(position_error: float = 0.05) -> _Callable[[np.ndarray, np.ndarray], tuple[bool, np.ndarray]]:
    """Convergence test on positions.

    Returns:
        ``check(states, positions) -> (all_done, mask)``: ``states`` 2 x N or
        more rows (x, y used), ``positions`` 2 x N; ``mask`` is distance <=
        ``position_error`` (m, default 0.05).
    """

    def check(states: np.ndarray, positions: np.ndarray) -> tuple[bool, np.ndarray]:
        n = states.shape[1]
        assert states.shape[0] >= 2, f"states must be at least 2xN. Got {states.shape[0]}x{states.shape[1]}."
        assert positions.shape[0] == 2, f"positions must be 2xN. Got {positions.shape[0]}x{positions.shape[1]}."
        assert positions.shape[1] == n, \
            f"states and positions must have the same number of columns ({n} vs {positions.shape[1]})."
        mask = np.linalg.norm(states[:2, :] - positions[:2, :], axis=0) <= position_error
        return bool(np.all(mask)), mask

    return check


def rotation_matrix(theta: float | NDArray[np.floating]) -> NDArray[np.floating]:
    """Planar rotations as homogeneous 3 x 3 x N float64 (``R[:, :, k]`` rotates by ``theta[k]``, rad).

    ``theta`` may be a scalar or any array (flattened).
    """
    angles = np.atleast_1d(theta).flatten()
    c, s = np.cos(angles), np.sin(angles)
    rotations = np.zeros((3, 3, angles.size))
    rotations[0, 0, :], rotations[0, 1, :] = c, -s
    rotations[1, 0, :], rotations[1, 1, :] = s, c
    rotations[2, 2, :] = 1.0
    return rotations


def unique_filename(file_name: str) -> str:
    """``file_name`` + ``_YYYY_MM_DD_HH_MM_SS.npy`` (local time now)."""
    return f"{file_name}_{datetime.now().strftime('%Y_%m_%d_%H_%M_%S')}.npy"


# The reference imports ARobotarium at the top. Here the simulator module
# (rps._v2.robotarium) imports this one, so the name is bound last, once the
# functions above exist: importing this module first pulls the simulator in
# and gets it; while the simulator itself is being imported it is not there
# yet, and the facade rps.utilities.misc binds it afterwards.
try:
    from rps._v2.robotarium import ARobotarium
except ImportError:
    pass
