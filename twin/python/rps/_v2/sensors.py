"""The robots' time-of-flight distance sensors (API generation V2).

Each robot carries ``S`` (7 on the testbed) sensors, given in the body frame
as a ``3 x S`` array ``[x; y; heading]`` (m, m, rad). A reading is the
distance (m) from the sensor along its ray to the nearest line-segment
obstacle (and, in :func:`simulate_distance_sensors`, the nearest other robot,
a disc), or -1 when nothing lies within range. A hit is then passed through
the testbed's mixture model, drawing from numpy's global RNG per hit, robot
by robot and sensor by sensor: ``np.random.rand() < dropout`` gives -1; else
``np.random.rand() < outlier`` gives ``np.random.uniform(0, range)``; else
``clip(d + error * d * np.random.randn(), 0, range)``. With all three
probabilities / the error at 0 the readings are exact (still drawing).

The star-import namespace is the reference's: ``np``, ``NDArray`` and the two
functions.
"""

import numpy as np
from numpy.typing import NDArray

_PARALLEL = 1e-10


def _rays(poses: np.ndarray, sensors: np.ndarray, sensor_range: float) -> tuple[np.ndarray, np.ndarray]:
    """Ray origins and vectors (end - start), both N x S x 2 (m)."""
    c, s = np.cos(poses[2, :])[:, None], np.sin(poses[2, :])[:, None]
    sx, sy = sensors[0, :][None, :], sensors[1, :][None, :]
    start = np.stack((c * sx + -s * sy + poses[0, :, None], s * sx + c * sy + poses[1, :, None]), axis=-1)
    angle = poses[2, :, None] + sensors[2, :][None, :]
    end = start + sensor_range * np.stack((np.cos(angle), np.sin(angle)), axis=-1)
    return start, end - start


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _segment_hits(start: np.ndarray, ray: np.ndarray, obstacles: NDArray[np.floating] | None,
                  sensor_range: float) -> np.ndarray:
    """Nearest segment crossing per ray (N x S, m); ``sensor_range`` where none."""
    nearest = np.full(start.shape[:2], float(sensor_range))
    if obstacles is None:
        return nearest
    obstacles = np.asarray(obstacles, dtype=float)
    if obstacles.size == 0:
        return nearest
    seg_start = obstacles[:, 0, :]                      # M x 2
    seg = obstacles[:, 1, :] - seg_start                # M x 2
    r = ray[:, :, None, :]                              # N x S x 1 x 2
    q = seg_start[None, None, :, :] - start[:, :, None, :]
    denom = _cross(r, seg[None, None, :, :])            # N x S x M
    live = np.abs(denom) >= _PARALLEL
    safe = np.where(live, denom, 1.0)
    t = _cross(q, seg[None, None, :, :]) / safe
    u = _cross(q, r) / safe
    hit = live & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
    point = start[:, :, None, :] + t[..., None] * r
    distance = np.linalg.norm(point - start[:, :, None, :], axis=-1)
    return np.minimum(nearest, np.min(np.where(hit, distance, np.inf), axis=-1))


def _robot_hits(start: np.ndarray, ray: np.ndarray, centres: np.ndarray, diameter: float) -> np.ndarray:
    """Nearest entry into another robot's disc per ray (N x S, m); inf where none."""
    n = centres.shape[1]
    length = np.linalg.norm(ray, axis=-1)               # N x S
    unit = ray / length[..., None]
    to_other = centres.T[None, None, :, :] - start[:, :, None, :]   # N x S x N x 2
    along = to_other[..., 0] * unit[:, :, None, 0] + to_other[..., 1] * unit[:, :, None, 1]
    closest = start[:, :, None, :] + along[..., None] * unit[:, :, None, :]
    across = np.linalg.norm(closest - centres.T[None, None, :, :], axis=-1)
    radius = diameter / 2
    ahead = (along >= 0) & (along <= length[..., None]) & (across <= radius)
    with np.errstate(invalid="ignore"):
        entry = along - np.sqrt(radius ** 2 - across ** 2)
    hit = ahead & (entry >= 0) & ~np.eye(n, dtype=bool)[:, None, :]
    return np.min(np.where(hit, entry, np.inf), axis=-1, initial=np.inf)


def _readings(nearest: np.ndarray, sensor_range: float, error: float, dropout: float,
              outlier: float) -> NDArray[np.floating]:
    """Apply the mixture model to the N x S true distances; returns S x N readings."""
    readings = np.full(nearest.shape, -1.0)
    for i, j in np.argwhere(nearest < sensor_range):     # robot-major, as the testbed draws
        d = nearest[i, j]
        if np.random.rand() < dropout:
            continue
        if np.random.rand() < outlier:
            readings[i, j] = np.random.uniform(0, sensor_range)
        else:
            readings[i, j] = np.clip(d + error * d * np.random.randn(), 0, sensor_range)
    return readings.T.copy()


def simulate_distance_sensors_without_robots(
    poses: NDArray[np.floating],
    obstacles: NDArray[np.floating],
    distance_sensors_orientation: NDArray[np.floating],
    distance_sensor_range: float,
    distance_sensor_error: float,
    distance_sensor_dropout_prob: float,
    distance_sensor_outlier_prob: float,
) -> NDArray[np.floating]:
    """Distance readings against the obstacles only (other robots are invisible).

    Args:
        poses: 3 x N robot poses (m, m, rad); the sensors sit on the pose itself.
        obstacles: M x 2 x 2 segments (``[k, 0]`` start, ``[k, 1]`` end, m), or None / empty.
        distance_sensors_orientation: 3 x S body-frame sensor placements.
        distance_sensor_range: m (1.2 on the testbed); a hit must be strictly nearer.
        distance_sensor_error: noise sigma as a fraction of the distance (0.03).
        distance_sensor_dropout_prob: probability a hit reads -1 (0.035).
        distance_sensor_outlier_prob: probability a hit reads uniform [0, range) (0.014).

    Returns:
        S x N float64 readings (m), -1 where nothing was seen or it dropped out.
        Segments parallel to a ray (|cross| < 1e-10) are skipped.
    """
    start, ray = _rays(poses, distance_sensors_orientation, distance_sensor_range)
    nearest = _segment_hits(start, ray, obstacles, distance_sensor_range)
    return _readings(nearest, distance_sensor_range, distance_sensor_error,
                     distance_sensor_dropout_prob, distance_sensor_outlier_prob)


def simulate_distance_sensors(
    poses: NDArray[np.floating],
    obstacles: NDArray[np.floating],
    distance_sensors_orientation: NDArray[np.floating],
    robot_diameter: float,
    robot_center_offset: float,
    distance_sensor_range: float,
    distance_sensor_error: float,
    distance_sensor_dropout_prob: float,
    distance_sensor_outlier_prob: float,
) -> NDArray[np.floating]:
    """Distance readings against the obstacles and the other robots.

    Every robot's pose is first moved ``robot_center_offset`` (m, 0.01 on the
    testbed) forwards along its heading; the sensors are placed from that point
    and the other robots are discs of ``robot_diameter`` (m, 0.11) centred
    there. A disc counts when the closest point of the ray to its centre lies on
    the ray (0 <= projection <= ray length) and the entry distance is >= 0 (a
    sensor inside a disc does not see it). Other arguments and the result as in
    :func:`simulate_distance_sensors_without_robots`; ``poses`` is not modified.
    """
    moved = np.array(poses, dtype=float, copy=True)
    moved[:2, :] += robot_center_offset * np.array([np.cos(moved[2, :]), np.sin(moved[2, :])])
    start, ray = _rays(moved, distance_sensors_orientation, distance_sensor_range)
    nearest = _segment_hits(start, ray, obstacles, distance_sensor_range)
    nearest = np.minimum(nearest, _robot_hits(start, ray, moved[:2, :], robot_diameter))
    return _readings(nearest, distance_sensor_range, distance_sensor_error,
                     distance_sensor_dropout_prob, distance_sensor_outlier_prob)
