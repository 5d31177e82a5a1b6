"""The robots' onboard sensors (wheel encoders, accelerometer, gyro,
magnetometer, heading), computed from what the twin reports: each robot's
true forward and angular speed over the last step and its observed heading,
with the noise models of the testbed's simulator.

Readings are computed when a script asks for them, not every step: most
scripts never read them, and a step stays cheap. Encoders integrate every
step's wheel turns (with the per-step rounding and noise of the simulator)
when read; the other sensors report the latest step, drawn once per step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SensorConstants:
    """A generation's sensor constants."""

    time_step_s: float
    wheel_radius_m: float
    base_length_m: float
    encoder_counts_per_revolution: float
    motor_gear_ratio: float
    encoder_noise_std: float
    accelerometer_noise_stds: Array
    gyro_noise_stds: Array
    magnetometer_noise_stds: Array
    magnetometer_xy_avg: float
    magnetometer_z_avg: float
    orientation_noise_std_deg: float
    #: IMU position in the robot frame ``[x, y]`` (m).
    imu_offset_m: Array


class Sensors:
    """The sensors of ``n`` robots, fed one step at a time."""

    def __init__(self, n: int, constants: SensorConstants, rng: np.random.Generator) -> None:
        self.n = n
        self.c = constants
        self._rng = rng
        self._speeds = np.zeros((2, n))
        self._old = np.zeros((2, n))
        self._heading = np.zeros(n)
        self._iteration = 0
        self._pending: list[Array] = []
        self._counts = np.zeros((2, n))
        self._cache: dict[str, tuple[int, Array]] = {}

    def update(self, iteration: int, speeds: Array, heading: Array) -> None:
        """One step: true ``[v; omega]`` (2 x N) and observed headings."""
        self._old = self._speeds
        self._speeds = speeds
        self._heading = heading
        self._iteration = iteration
        self._pending.append(speeds)
        if len(self._pending) >= 1024:
            self._fold()

    def _wheels(self, speeds: Array) -> Array:
        r, l = self.c.wheel_radius_m, self.c.base_length_m
        return np.stack([(2 * speeds[..., 0, :] - l * speeds[..., 1, :]) / (2 * r), (2 * speeds[..., 0, :] + l * speeds[..., 1, :]) / (2 * r)], axis=-2)

    def _fold(self) -> None:
        if not self._pending:
            return
        steps = np.stack(self._pending)  # K x 2 x N
        self._pending = []
        c = self.c
        delta = self._wheels(steps) * c.time_step_s * c.encoder_counts_per_revolution * c.motor_gear_ratio / (2 * np.pi)
        noise = c.encoder_noise_std * np.sqrt(np.maximum(np.abs(delta), 1.0)) * self._rng.standard_normal(delta.shape)
        self._counts += np.round(delta + noise).sum(axis=0)

    def encoders(self) -> Array:
        """Counts per wheel (2 x N) since the start."""
        self._fold()
        return self._counts

    def _once(self, name: str, make: Callable[[], Array]) -> Array:
        hit = self._cache.get(name)
        if hit is None or hit[0] != self._iteration:
            hit = (self._iteration, make())
            self._cache[name] = hit
        return hit[1]

    def accelerations(self) -> Array:
        """The IMU's accelerations (3 x N, m/s^2): forward, tangential and
        centripetal terms at the IMU's offset, gravity on z, and noise."""

        def make() -> Array:
            c = self.c
            dt = c.time_step_s
            lin = (self._speeds[0] - self._old[0]) / dt
            ang = (self._speeds[1] - self._old[1]) / dt
            wz = self._speeds[1]
            ox, oy = c.imu_offset_m[0], c.imu_offset_m[1]
            acc = np.vstack([lin - ang * oy - wz**2 * ox, ang * ox - wz**2 * oy, np.full(self.n, -9.81)])
            return acc + c.accelerometer_noise_stds.reshape(3, 1) * self._rng.standard_normal((3, self.n))

        return self._once("acc", make)

    def gyros(self) -> Array:
        """The gyro's angular rates (3 x N, rad/s), yaw rate on z."""

        def make() -> Array:
            z = np.zeros(self.n)
            return np.vstack([z, z, self._speeds[1]]) + self.c.gyro_noise_stds.reshape(3, 1) * self._rng.standard_normal((3, self.n))

        return self._once("gyro", make)

    def magnetic_fields(self) -> Array:
        """The magnetometer's field (3 x N, uT) at the robots' headings."""

        def make() -> Array:
            c, th = self.c, self._heading
            field = np.vstack([c.magnetometer_xy_avg * np.cos(th), -c.magnetometer_xy_avg * np.sin(th), np.full(self.n, c.magnetometer_z_avg)])
            return field + c.magnetometer_noise_stds.reshape(3, 1) * self._rng.standard_normal((3, self.n))

        return self._once("mag", make)

    def orientations(self) -> Array:
        """Headings in degrees in [0, 360), with noise (N)."""

        def make() -> Array:
            deg = np.degrees(self._heading) + self.c.orientation_noise_std_deg * self._rng.standard_normal(self.n)
            return np.mod(deg, 360.0)

        return self._once("orient", make)


def endpoints(poses: Array, distances: Array, sensors: Array) -> Array:
    """Where each reading hits (2 x 7 x N; NaN where a reading is negative):
    sensor ``j`` of robot ``i`` sits at ``sensors[:2, j]`` in the robot's
    frame and looks along ``sensors[2, j]``."""
    c, s = np.cos(poses[2]), np.sin(poses[2])
    sx = poses[0][None, :] + c[None, :] * sensors[0][:, None] - s[None, :] * sensors[1][:, None]
    sy = poses[1][None, :] + s[None, :] * sensors[0][:, None] + c[None, :] * sensors[1][:, None]
    a = poses[2][None, :] + sensors[2][:, None]
    out = np.stack([sx + distances * np.cos(a), sy + distances * np.sin(a)])
    out[:, distances < 0] = np.nan
    return out
