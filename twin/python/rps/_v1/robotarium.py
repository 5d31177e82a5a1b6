"""The simulator's classic (v1) ``Robotarium``, run in the twin.

``Robotarium(number_of_robots, show_figure, sim_in_real_time,
initial_conditions, use_distance_sensors, obstacles)`` (positional allowed)
places the robots at the initial conditions (v1 has no drive-in phase).
``get_poses()`` is the overhead camera's view, ``step()`` one step of the
twin's pipeline, ``call_at_scripts_end()`` prints the "##### DEBUG OUTPUT
#####" block from the twin's end-of-run checks.
"""

from __future__ import annotations

import math
from typing import Optional

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle
from numpy.typing import NDArray

from rps._figure import FigureLink, RobotPatches
from rps._link import Link, Observation
from rps._sensors import SensorConstants, Sensors, endpoints
from rps._v1 import misc


class RobotariumABC:
    """The v1 simulator's constants, state and sensors."""

    def __init__(
        self,
        number_of_robots: int = -1,
        show_figure: bool = True,
        sim_in_real_time: bool = True,
        initial_conditions: NDArray[np.floating] = np.array([]),
        use_distance_sensors: bool = False,
        obstacles: Optional[NDArray[np.floating]] = None,
    ) -> None:
        assert isinstance(number_of_robots, int), (
            "The number of robots used argument (number_of_robots) provided to create the Robotarium object must "
            f"be an integer type. Recieved type {type(number_of_robots).__name__!r}."
        )
        assert isinstance(initial_conditions, np.ndarray), (
            "The initial conditions array argument (initial_conditions) provided to create the Robotarium object "
            f"must be a numpy ndarray. Recieved type {type(initial_conditions).__name__!r}."
        )
        assert isinstance(show_figure, bool), (
            "The display figure window argument (show_figure) provided to create the Robotarium object must be "
            f"boolean type. Recieved type {type(show_figure).__name__!r}."
        )
        assert isinstance(sim_in_real_time, bool), (
            "The simulation running at 0.033s per loop (sim_real_time) provided to create the Robotarium object "
            f"must be boolean type. Recieved type {type(sim_in_real_time).__name__!r}."
        )
        assert isinstance(use_distance_sensors, bool), (
            "The use_distance_sensors argument provided to create the Robotarium object must be boolean type. "
            f"Recieved type {type(use_distance_sensors).__name__!r}."
        )
        if obstacles is not None:
            assert isinstance(obstacles, np.ndarray), (
                "The obstacles array argument (obstacles) provided to create the Robotarium object must be a numpy "
                f"ndarray. Recieved type {type(obstacles).__name__!r}."
            )
        assert 0 <= number_of_robots <= 50, (
            f"Requested {number_of_robots!r} robots to be used when creating the Robotarium object. The deployed "
            "number of robots must be between 0 and 50."
        )
        if initial_conditions.size > 0:
            assert initial_conditions.shape == (3, number_of_robots), (
                "Initial conditions provided when creating the Robotarium object must of size 3xN, where N is the "
                f"number of robots used. Expected a 3 x {number_of_robots!r} array but recieved a "
                f"{initial_conditions.shape[0]!r} x {initial_conditions.shape[1]!r} array."
            )
        N = number_of_robots
        self.number_of_robots = N
        self.show_figure = show_figure
        self.initial_conditions = initial_conditions
        self.boundaries = [-1.6, -1, 3.2, 2]
        self.time_step = 0.033
        self.robot_diameter = 0.11
        self.wheel_radius = 0.016
        self.base_length = 0.105
        self.max_linear_velocity = 0.2
        self.max_angular_velocity = 2 * (self.wheel_radius / self.robot_diameter) * (self.max_linear_velocity / self.wheel_radius)
        self.max_wheel_velocity = self.max_linear_velocity / self.wheel_radius
        self.robot_radius = self.robot_diameter / 2
        self.robot_length = 0.095
        self.robot_width = 0.09
        self.encoder_counts_per_revolution = 28.0
        self.motor_gear_ratio = 100.37
        self.encoder_noise_std = 0.25
        self.collision_offset = 0.025
        self.collision_diameter = 0.135
        self.distance_sensors_enabled = use_distance_sensors
        self.distance_sensor_range = 1.2
        self.distance_sensors_orientation = np.array(
            [
                [-0.04, 0.0, 0.04, 0.05, 0.04, 0.0, -0.04],
                [0.04, 0.06, 0.05, 0.0, -0.05, -0.06, -0.04],
                [math.pi, math.pi / 2, math.pi / 4, 0.0, -math.pi / 4, -math.pi / 2, -math.pi],
            ]
        )
        self.distance_sensor_error = 0.03
        self.distance_sensor_dropout_prob = 0.035
        self.distance_sensor_outlier_prob = 0.014
        self.imu_orientation = np.array([[0.0594 - 0.00319], [0.0344628 - 0.0475], [0.0]])
        self.obstacles = obstacles
        self.velocities = np.zeros((2, N))
        self.velocities_old = np.zeros((2, N))
        self.poses = initial_conditions
        if initial_conditions.size == 0:
            self.poses = misc.generate_initial_conditions(N, spacing=0.2, width=2.5, height=1.5)
        self.gyro_noise_stds = np.array([0.001663, 0.001216, 0.002372])
        self.magnetometer_noise_stds = np.array([3.275843, 2.365798, 5.232685])
        self.magnetometer_z_avg = -39.8594
        self.magnetometer_xy_avg = 6.0712
        self.accelerometer_noise_stds = np.array([0.012929, 0.012127, 0.052979])
        self.orientation_noise_std = 0.310830
        self.distances = -1 * np.ones((7, N))
        self.initial_encoders = np.zeros((2, N))
        self.leds = np.zeros((3, N))
        seed = Link.get().welcome.get("seed", 0)
        self._sensors = Sensors(
            N,
            SensorConstants(
                time_step_s=self.time_step,
                wheel_radius_m=self.wheel_radius,
                base_length_m=self.base_length,
                encoder_counts_per_revolution=self.encoder_counts_per_revolution,
                motor_gear_ratio=self.motor_gear_ratio,
                encoder_noise_std=self.encoder_noise_std,
                accelerometer_noise_stds=self.accelerometer_noise_stds,
                gyro_noise_stds=self.gyro_noise_stds,
                magnetometer_noise_stds=self.magnetometer_noise_stds,
                magnetometer_xy_avg=self.magnetometer_xy_avg,
                magnetometer_z_avg=self.magnetometer_z_avg,
                orientation_noise_std_deg=self.orientation_noise_std,
                imu_offset_m=self.imu_orientation[:2, 0],
            ),
            np.random.default_rng([int(seed) % 2**63, 1]),
        )
        self.figure, self.axes = plt.subplots()
        self.axes.set_axis_off()
        self._robot_patches: Optional[RobotPatches] = None
        self._figure_link: Optional[FigureLink] = None
        if show_figure:
            b = self.boundaries
            self._robot_patches = RobotPatches(self.axes, self.poses, self.robot_diameter)
            self.boundary_patch = self.axes.add_patch(Rectangle(b[:2], b[2], b[3], fill=False))
            self.axes.set_xlim(b[0] - 0.1, b[0] + b[2] + 0.1)
            self.axes.set_ylim(b[1] - 0.1, b[1] + b[3] + 0.1)
            self.axes.set_aspect("equal")
            plt.subplots_adjust(left=-0.03, right=1.03, bottom=-0.03, top=1.03, wspace=0, hspace=0)
            self._figure_link = FigureLink(self.figure, self.axes)
        else:
            self.figure.set_visible(False)

    def set_velocities(self, ids: NDArray[np.integer], velocities: NDArray[np.floating]) -> None:
        """Sets the ``[v; w]`` commands of robots ``ids``, first clamped to
        |v| <= 0.2 m/s and |w| <= 3.64 rad/s (in place, as v1 does)."""
        assert len(ids) == velocities.shape[1], (
            "The number of robot ids provided to set_velocities must match the number of velocity columns "
            f"provided. Received {len(ids)!r} ids and {velocities.shape[1]!r} velocity columns."
        )
        ids = np.asarray(ids)
        fast = np.where(np.abs(velocities[0, :]) > self.max_linear_velocity)
        velocities[0, fast] = self.max_linear_velocity * np.sign(velocities[0, fast])
        fast = np.where(np.abs(velocities[1, :]) > self.max_angular_velocity)
        velocities[1, fast] = self.max_angular_velocity * np.sign(velocities[1, fast])
        self.velocities[:, ids] = velocities

    def set_leds(self, ids: NDArray[np.integer], leds: NDArray[np.floating]) -> None:
        """Sets the LED colours (3 x len(ids)) of robots ``ids``."""
        assert len(ids) == leds.shape[1], (
            "The number of robot ids provided to set_leds must match the number of led columns provided. "
            f"Received {len(ids)!r} ids and {leds.shape[1]!r} led columns."
        )
        assert leds.shape[0] == 3, (
            f"The number of rows in the leds array provided to set_leds must be 3. Received {leds.shape[0]!r} rows."
        )
        self.leds[:, ids] = leds

    def get_distances(self) -> NDArray[np.floating]:
        """The 7 x N distance readings (m; -1 where nothing is seen)."""
        return self.distances.copy()

    @property
    def distance_end_points(self) -> NDArray[np.floating]:
        """The 2 x 7N points the readings hit (robot by robot, NaN where none)."""
        ends = endpoints(self.poses, self.distances, self.distance_sensors_orientation)
        return np.transpose(ends, (0, 2, 1)).reshape(2, -1)

    def transform_distance_readings(self) -> NDArray[np.floating]:
        """The 2 x 7N points the distance readings hit, in the arena frame."""
        return self.distance_end_points

    @property
    def accelerations(self) -> NDArray[np.floating]:
        """The IMU's 3 x N accelerations (m/s^2)."""
        return self._sensors.accelerations()

    @property
    def orientations(self) -> NDArray[np.floating]:
        """The N headings (degrees in [0, 360))."""
        return self._sensors.orientations()

    @property
    def magnetic_fields(self) -> NDArray[np.floating]:
        """The magnetometer's 3 x N readings (uT)."""
        return self._sensors.magnetic_fields()

    @property
    def gyros(self) -> NDArray[np.floating]:
        """The gyro's 3 x N rates (rad/s)."""
        return self._sensors.gyros()

    @property
    def encoders(self) -> NDArray[np.floating]:
        """The 2 x N encoder counts since the start."""
        return self._sensors.encoders()

    def get_accelerations(self) -> NDArray[np.floating]:
        return self.accelerations.copy()

    def get_orientations(self) -> NDArray[np.floating]:
        return self.orientations.copy()

    def get_magnetic_fields(self) -> NDArray[np.floating]:
        return self.magnetic_fields.copy()

    def get_gyros(self) -> NDArray[np.floating]:
        return self.gyros.copy()

    def get_encoders(self) -> NDArray[np.integer]:
        return np.int32(self.encoders) - np.int32(self.initial_encoders)

    def _uni_to_diff(self, dxu: NDArray[np.floating]) -> NDArray[np.floating]:
        r, l = self.wheel_radius, self.base_length
        return np.vstack([(2 * dxu[0, :] - l * dxu[1, :]) / (2 * r), (2 * dxu[0, :] + l * dxu[1, :]) / (2 * r)])

    def _diff_to_uni(self, dxdd: NDArray[np.floating]) -> NDArray[np.floating]:
        r, l = self.wheel_radius, self.base_length
        return np.vstack([r / 2 * (dxdd[0, :] + dxdd[1, :]), r / l * (dxdd[1, :] - dxdd[0, :])])

    def _threshold(self, dxu: NDArray[np.floating]) -> NDArray[np.floating]:
        wheels = self._uni_to_diff(dxu)
        over = np.abs(wheels) > self.max_wheel_velocity
        wheels[over] = self.max_wheel_velocity * np.sign(wheels[over])
        return self._diff_to_uni(wheels)

    def _sense(self, obs: Observation, iteration: int) -> None:
        """The sensors from the twin's report (v1's noise models)."""
        self._sensors.update(iteration, obs.speeds, self.poses[2])
        if self.distance_sensors_enabled and obs.distances is not None:
            self.distances = obs.distances


class Robotarium(RobotariumABC):
    """The v1 simulator's ``Robotarium``, in the twin."""

    def __init__(
        self,
        number_of_robots: int = -1,
        show_figure: bool = True,
        sim_in_real_time: bool = True,
        initial_conditions: NDArray[np.floating] = np.array([]),
        use_distance_sensors: bool = False,
        obstacles: NDArray[np.floating] = np.full((1, 2, 2), np.nan),
    ) -> None:
        super().__init__(number_of_robots, show_figure, sim_in_real_time, initial_conditions, use_distance_sensors, obstacles)
        self._link = Link.get()
        # v1 writes a segment as [[x1, x2], [y1, y2]]; the twin takes points.
        segments = None
        if obstacles is not None and np.size(obstacles) > 0:
            segments = np.transpose(np.asarray(obstacles, dtype=float), (0, 2, 1))
        obs = self._link.init(
            number_of_robots, self.poses, self.poses, False, use_distance_sensors, segments, show_figure, sim_in_real_time
        )
        self.poses = obs.poses
        self.sim_in_real_time = sim_in_real_time
        self._called_step_already = True
        self._checked_poses_already = False
        self._errors: dict[str, object] = {}
        self._iterations = 0
        if show_figure and self.obstacles is not None:
            for k in range(self.obstacles.shape[0]):
                self.axes.add_line(
                    Line2D([self.obstacles[k, 0, 0], self.obstacles[k, 0, 1]], [self.obstacles[k, 1, 0], self.obstacles[k, 1, 1]], linewidth=4, color="0.5")
                )

    def get_poses(self) -> NDArray[np.floating]:
        """The robots' poses 3 x N as the overhead camera sees them; once per
        ``step()``."""
        assert not self._checked_poses_already, "Can only call get_poses() once per call of step()."
        self._called_step_already = False
        self._checked_poses_already = True
        return self.poses.copy()

    def call_at_scripts_end(self) -> None:
        """Prints the "##### DEBUG OUTPUT #####" block: the twin's end-of-run
        checks in v1's words."""
        if self._figure_link is not None:
            self._figure_link.maybe_send(self._iterations, force=True)
        print(self._link.verdict()["text"], end="")

    def step(self) -> None:
        """Sends the commands to the twin and advances one time step."""
        assert not self._called_step_already, "Make sure to call get_poses before calling step() again."
        self._called_step_already = True
        self._checked_poses_already = False
        self._iterations += 1
        obs = self._link.step(self.velocities, False)
        self.poses = obs.poses
        self._sense(obs, self._iterations)
        if self._figure_link is not None:
            self._figure_link.note_changes()
            if self._robot_patches is not None:
                self._robot_patches.update(self.poses)
            self._figure_link.settle()
            self._figure_link.maybe_send(self._iterations)
