"""The simulator's V2 ``Robotarium``, run in the twin.

``Robotarium(number_of_robots=N, ...)`` (keywords only) places the robots
on the testbed's charger slots and, unless ``skip_initialization``, drives
them to the initial conditions as the testbed does before an experiment
(those steps count as iterations but are not checked). ``get_poses()`` is
the overhead camera's view, ``step()`` one step of the twin's pipeline.
``debug()`` prints the testbed's verdict from the twin's end-of-run checks.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rps._link import Link, Observation
from rps._sensors import SensorConstants, Sensors, endpoints
from rps._v2.barrier_certificates import create_uni_barrier_certificate
from rps._v2.controllers import create_pose_controller_hybrid
from rps._v2.misc import create_at_pose, determine_font_size, generate_initial_poses, generate_random_poses


class ARobotarium(ABC):
    """The V2 simulator's constants, state and sensor models."""

    TIME_STEP = 0.033
    MAX_LINEAR_VELOCITY = 0.2
    ROBOT_DIAMETER = 0.11
    WHEEL_RADIUS = 0.016
    BASE_LENGTH = 0.11
    COLLISION_DIAMETER = 0.135
    COLLISION_OFFSET = 0.025
    BOUNDARIES = np.array([-1.6, 1.6, -1.0, 1.0])
    CENTER_OFFSET = 0.01

    DISTANCE_SENSOR_ERROR = 0.03
    DISTANCE_SENSOR_DROPOUT_PROB = 0.035
    DISTANCE_SENSOR_OUTLIER_PROB = 0.014
    DISTANCE_SENSOR_RANGE = 1.2
    DISTANCE_SENSORS_ORIENTATION = np.array(
        [
            [-0.04, 0.0, 0.04, 0.05, 0.04, 0.0, -0.04],
            [0.04, 0.06, 0.05, 0.0, -0.05, -0.06, -0.04],
            [math.pi, math.pi / 2, math.pi / 4, 0.0, -math.pi / 4, -math.pi / 2, -math.pi],
        ]
    )

    ENCODER_COUNTS_PER_REVOLUTION = 28
    MOTOR_GEAR_RATIO = 100.37
    IMU_ORIENTATION = np.array([0.0594 - 0.00319, 0.0344628 - 0.0475, 0.0])
    ENCODER_NOISE_STD = 0.25
    ACCELEROMETER_NOISE_STDS = np.array([0.012929, 0.012127, 0.052979])
    GYRO_NOISE_STDS = np.array([0.001663, 0.001216, 0.002372])
    MAGNETOMETER_NOISE_STDS = np.array([3.275843, 2.365798, 5.232685])
    MAGNETOMETER_Z_AVG = -39.8594
    MAGNETOMETER_XY_AVG = 6.0712
    ORIENTATION_NOISE_STD = 0.310830

    MAX_WHEEL_VELOCITY = MAX_LINEAR_VELOCITY / WHEEL_RADIUS
    MAX_ANGULAR_VELOCITY = 2.0 * (WHEEL_RADIUS / ROBOT_DIAMETER) * (MAX_LINEAR_VELOCITY / WHEEL_RADIUS)

    def __init__(self, **kwargs: Any) -> None:
        N = kwargs.get("number_of_robots", 0)
        self.show_obstacles = kwargs.get("show_obstacles", True)
        self.show_arena_boundaries = kwargs.get("show_arena_boundaries", True)
        self.show_robot_patches = kwargs.get("show_robot_patches", True)
        self.show_distance_endpoints = kwargs.get("show_distance_endpoints", True)
        self.show_distance_rays = kwargs.get("show_distance_rays", False)
        assert 0 <= N <= 50, "Number of robots must be >= 0 and <= 50"
        self.number_of_robots = N
        self.show_figure = kwargs.get("show_figure", False)
        initial = kwargs.get("initial_conditions", np.array([]))
        self._poses: NDArray[np.float64] = initial.copy() if initial.size > 0 else np.zeros((3, N))
        self._velocities = np.zeros((2, N))
        self._velocities_old = np.zeros((2, N))
        self._distances = np.full((7, N), np.nan)
        self._leds = np.zeros((3, N))
        self._distance_sensors_enabled = kwargs.get("use_distance_sensors", False)
        self._cm: Any = None
        self.obstacles = kwargs.get("obstacles", None)
        # The sensors' noise: its own stream, seeded from the run, so the
        # script's own numpy draws are the same whatever sensors it reads.
        seed = Link.get().welcome.get("seed", 0)
        self._sensors = Sensors(N, _CONSTANTS, np.random.default_rng([int(seed) % 2**63, 2]))
        # matplotlib is imported only for a figure (it takes a second).
        self._robot_patches: Any = None
        self._figure_link: Any = None
        if self.show_figure:
            self._initialize_visualization()
        self.initializing = True

    @abstractmethod
    def get_poses(self) -> NDArray[np.floating]: ...

    @abstractmethod
    def initialize(self, initial_conditions: NDArray[np.floating]) -> None: ...

    @abstractmethod
    def step(self) -> None: ...

    @abstractmethod
    def debug(self) -> None: ...

    def set_velocities(self, ids: NDArray[np.integer], velocities: NDArray[np.floating]) -> None:
        """Sets the ``[v; omega]`` commands (2 x len(ids)) of robots ``ids``."""
        assert velocities.shape[1] <= self.number_of_robots, (
            f"Column count of velocities ({velocities.shape[1]}) must be <= number_of_robots ({self.number_of_robots})"
        )
        self._velocities[:, ids] = velocities

    def robot_colormap(self) -> Any:
        """The colour map the simulator colours robots with (tab20)."""
        if self._cm is None:
            import matplotlib

            self._cm = matplotlib.colormaps["tab20"]
        return self._cm

    def get_distances(self) -> NDArray[np.floating]:
        """The 7 x N distance readings (m; -1 where nothing is seen, NaN
        before the first step)."""
        return self._distances.copy()

    def get_distance_endpoints(self) -> NDArray[np.floating]:
        """The 2 x 7 x N points the distance readings hit (NaN where none)."""
        return endpoints(self._poses, self._distances, self.DISTANCE_SENSORS_ORIENTATION)

    def get_accelerations(self) -> NDArray[np.floating]:
        """The IMU's 3 x N accelerations (m/s^2), gravity included."""
        return self._sensors.accelerations().copy()

    def get_orientations(self) -> NDArray[np.floating]:
        """The IMU's N headings (degrees in [0, 360))."""
        return self._sensors.orientations().copy()

    def get_magnetic_fields(self) -> NDArray[np.floating]:
        """The magnetometer's 3 x N readings (uT)."""
        return self._sensors.magnetic_fields().copy()

    def get_gyros(self) -> NDArray[np.floating]:
        """The gyro's 3 x N angular rates (rad/s)."""
        return self._sensors.gyros().copy()

    def get_encoders(self) -> NDArray[np.integer]:
        """The 2 x N wheel encoder counts since the start (int32)."""
        return np.int32(self._sensors.encoders())

    def _uni_to_diff(self, dxu: NDArray[np.floating]) -> NDArray[np.floating]:
        r, l = self.WHEEL_RADIUS, self.BASE_LENGTH
        return np.vstack([(2 * dxu[0, :] - l * dxu[1, :]) / (2 * r), (2 * dxu[0, :] + l * dxu[1, :]) / (2 * r)])

    def _diff_to_uni(self, dxdd: NDArray[np.floating]) -> NDArray[np.floating]:
        r, l = self.WHEEL_RADIUS, self.BASE_LENGTH
        return np.vstack([r / 2 * (dxdd[0, :] + dxdd[1, :]), r / l * (dxdd[1, :] - dxdd[0, :])])

    def _threshold(self, dxu: NDArray[np.floating]) -> NDArray[np.floating]:
        wheels = self._uni_to_diff(dxu)
        over = np.abs(wheels) > self.MAX_WHEEL_VELOCITY
        wheels[over] = self.MAX_WHEEL_VELOCITY * np.sign(wheels[over])
        return self._diff_to_uni(wheels)

    # -- sensors, from what the twin reports ------------------------------

    def _sense(self, obs: Observation, first: bool) -> None:
        """The sensors from an observation: the robots' true speeds drive the
        encoders and the IMU, the twin's ray casts the distance sensors
        (NaN until the first step, as V2)."""
        if not first:
            self._sensors.update(obs.step, obs.speeds, self._poses[2])
            if self._distance_sensors_enabled and obs.distances is not None:
                self._distances = obs.distances

    # -- the figure --------------------------------------------------------

    def _initialize_visualization(self) -> None:
        import matplotlib.pyplot as plt
        from matplotlib.lines import Line2D
        from matplotlib.patches import Rectangle

        from rps._figure import FigureLink, RobotPatches

        pad = 0.05
        b = self.BOUNDARIES
        scale = 2.5
        self._fig, self._axes_handle = plt.subplots(figsize=((b[1] - b[0] + 2 * pad) * scale, (b[3] - b[2] + 2 * pad) * scale))
        ax = self._axes_handle
        ax.set_aspect("equal")
        ax.set_xlim([b[0] - pad, b[1] + pad])
        ax.set_ylim([b[2] - pad, b[3] + pad])
        ax.axis("off")
        if self.show_arena_boundaries:
            ax.add_patch(Rectangle((b[0], b[2]), b[1] - b[0], b[3] - b[2], linewidth=2, edgecolor="k", facecolor="none"))
        if self.show_robot_patches:
            self._robot_patches = RobotPatches(ax, self._poses, self.ROBOT_DIAMETER)
        if self._distance_sensors_enabled and self.show_distance_endpoints:
            N = self.number_of_robots
            cm = self.robot_colormap()
            self._distance_endpoint_patches = [
                ax.scatter(np.full(7, np.nan), np.full(7, np.nan), s=50, color=cm(i % 20), zorder=3) for i in range(N)
            ]
        if self.show_obstacles and self.obstacles is not None:
            for k in range(self.obstacles.shape[0]):
                ax.add_line(
                    Line2D(
                        [self.obstacles[k, 0, 0], self.obstacles[k, 1, 0]],
                        [self.obstacles[k, 0, 1], self.obstacles[k, 1, 1]],
                        linewidth=4,
                        color="0.5",
                    )
                )
        plt.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=0.99)
        self._figure_link = FigureLink(self._fig, ax)

    def _draw(self, iteration: int) -> None:
        if not self.show_figure or self._figure_link is None:
            return
        self._figure_link.note_changes()
        if self._robot_patches is not None:
            self._robot_patches.update(self._poses)
        if not self.initializing and self._distance_sensors_enabled and self.show_distance_endpoints:
            ends = self.get_distance_endpoints()
            for i, patch in enumerate(self._distance_endpoint_patches):
                patch.set_offsets(ends[:, :, i].T)
        self._figure_link.settle()
        self._figure_link.maybe_send(iteration)


_CONSTANTS = SensorConstants(
    time_step_s=ARobotarium.TIME_STEP,
    wheel_radius_m=ARobotarium.WHEEL_RADIUS,
    base_length_m=ARobotarium.BASE_LENGTH,
    encoder_counts_per_revolution=ARobotarium.ENCODER_COUNTS_PER_REVOLUTION,
    motor_gear_ratio=ARobotarium.MOTOR_GEAR_RATIO,
    encoder_noise_std=ARobotarium.ENCODER_NOISE_STD,
    accelerometer_noise_stds=ARobotarium.ACCELEROMETER_NOISE_STDS,
    gyro_noise_stds=ARobotarium.GYRO_NOISE_STDS,
    magnetometer_noise_stds=ARobotarium.MAGNETOMETER_NOISE_STDS,
    magnetometer_xy_avg=ARobotarium.MAGNETOMETER_XY_AVG,
    magnetometer_z_avg=ARobotarium.MAGNETOMETER_Z_AVG,
    orientation_noise_std_deg=ARobotarium.ORIENTATION_NOISE_STD,
    imu_offset_m=ARobotarium.IMU_ORIENTATION[:2],
)


class Robotarium(ARobotarium):
    """The V2 simulator's ``Robotarium``, in the twin (keyword arguments
    only, as V2: ``number_of_robots``, ``show_figure=False``,
    ``initial_conditions``, ``use_distance_sensors=False``, ``obstacles``,
    ``sim_in_real_time=True``, ``skip_initialization=False`` and the
    ``show_*`` switches)."""

    def __init__(self, **kwargs: Any) -> None:
        number_of_robots = kwargs.get("number_of_robots", -1)
        show_figure = kwargs.get("show_figure", False)
        initial_conditions = kwargs.get("initial_conditions", np.array([]))
        use_distance_sensors = kwargs.get("use_distance_sensors", False)
        obstacles = kwargs.get("obstacles", None)
        sim_in_real_time = kwargs.get("sim_in_real_time", True)
        skip_initialization = kwargs.get("skip_initialization", False)
        assert isinstance(number_of_robots, int), (
            f"NumberOfRobots must be an integer. Received type {type(number_of_robots).__name__}."
        )
        assert isinstance(show_figure, bool), f"ShowFigure must be a boolean. Received type {type(show_figure).__name__}."
        assert isinstance(sim_in_real_time, bool), (
            f"SimInRealTime must be a boolean. Received type {type(sim_in_real_time).__name__}."
        )
        assert isinstance(use_distance_sensors, bool), (
            f"UseDistanceSensors must be a boolean. Received type {type(use_distance_sensors).__name__}."
        )
        assert isinstance(initial_conditions, np.ndarray), (
            f"InitialConditions must be a numpy ndarray. Received type {type(initial_conditions).__name__}."
        )
        b = ARobotarium.BOUNDARIES
        chargers = generate_initial_poses(
            number_of_robots,
            width=b[1] - b[0] - ARobotarium.ROBOT_DIAMETER,
            height=b[3] - b[2] - ARobotarium.ROBOT_DIAMETER,
        )
        if initial_conditions.size == 0:
            initial_conditions = generate_random_poses(number_of_robots, spacing=0.5, width=2.75, height=1.75)
        start = initial_conditions.copy() if skip_initialization else chargers
        link = Link.get()
        self._link = link
        super().__init__(
            number_of_robots=number_of_robots,
            show_figure=show_figure,
            initial_conditions=start,
            use_distance_sensors=use_distance_sensors,
            obstacles=obstacles,
            show_arena_boundaries=kwargs.get("show_arena_boundaries", True),
            show_robot_patches=kwargs.get("show_robot_patches", True),
            show_distance_endpoints=kwargs.get("show_distance_endpoints", True),
            show_distance_rays=kwargs.get("show_distance_rays", False),
            show_obstacles=kwargs.get("show_obstacles", True),
        )
        obs = link.init(
            number_of_robots,
            start,
            initial_conditions,
            not skip_initialization,
            use_distance_sensors,
            obstacles,
            show_figure,
            sim_in_real_time,
        )
        self._sim_in_real_time = sim_in_real_time
        self._called_step_already = True
        self._checked_poses_already = False
        self._iteration = 0
        self._observe(obs, first=True)
        if not skip_initialization:
            self.initialize(initial_conditions)
        self.initializing = False

    def _observe(self, obs: Observation, first: bool = False) -> None:
        self._poses = obs.poses
        self._sense(obs, first)

    def initialize(self, initial_conditions: NDArray[np.floating]) -> None:
        """Drives the robots from the chargers to ``initial_conditions`` under
        the unicycle barrier with a hybrid pose controller, giving a robot
        that stays stuck for 5 s a random waypoint nearby, as the testbed
        does before every experiment."""
        N = self.number_of_robots
        print(f"Initializing {N} robots to initial conditions...")
        label = None
        if self.show_figure:
            label = self._axes_handle.text(
                0, -0.5, "...INITIALIZING...", fontsize=determine_font_size(self, 0.1), color="b",
                fontweight="bold", horizontalalignment="center", verticalalignment="center", zorder=999,
            )
        barrier = create_uni_barrier_certificate()
        controller = create_pose_controller_hybrid(
            angular_velocity_limit=np.pi / 3.0, position_epsilon=0.03, position_error=0.05, rotation_error=0.1
        )
        at_pose = create_at_pose(position_error=0.05, rotation_error=0.2)
        b = self.BOUNDARIES
        stuck_steps = 5 * 30
        stuck_distance = 0.1
        x = self.get_poses()
        timers = np.zeros(N, dtype=int)
        anchors = x.copy()
        detour = np.zeros(N, dtype=bool)
        waypoints = generate_random_poses(N, spacing=0.4, width=2.75, height=1.75)

        def nearby(p: NDArray[np.floating]) -> NDArray[np.float64]:
            return np.array(
                [
                    np.random.uniform(low=min(p[0] + 0.25, b[1]), high=max(p[0] - 0.25, b[0])),
                    np.random.uniform(low=min(p[1] + 0.25, b[3]), high=max(p[1] - 0.25, b[2])),
                    np.random.uniform(low=-np.pi, high=np.pi),
                ]
            )

        # The testbed's hybrid controller keeps one phase flag per robot and
        # starts afresh whenever it is called for another number of robots;
        # its per-robot calls below each start afresh, and a full call after
        # any of them starts from fresh flags too. The flags are kept here so
        # the per-robot calls can be made in one vectorized call each.
        flags = np.ones(N)
        fresh = True
        step = 0
        self.step()
        arrived = at_pose(x, initial_conditions)
        while not arrived[0]:
            x = self.get_poses()
            if fresh:
                flags = np.ones(N)
            dxu, flags = controller(x, initial_conditions, in_approach_state=flags)
            arrived = at_pose(x, initial_conditions)
            # As the testbed: the robots "not yet there" are those whose
            # index is not among the values of at_pose's mask (a boolean
            # mask, so indices 0 and 1 stand for False and True).
            todo = np.arange(N)[~np.isin(np.arange(N), arrived[1])]
            fresh = False
            if todo.size:
                ones = np.ones(todo.size)
                to_waypoint, _ = controller(x[:, todo], waypoints[:, todo], in_approach_state=ones.copy())
                to_goal, _ = controller(x[:, todo], initial_conditions[:, todo], in_approach_state=ones.copy())
                goal_speed = np.linalg.norm(to_goal, axis=0)
            for k, i in enumerate(todo):
                moved = np.linalg.norm(anchors[:2, i] - x[:2, i])
                if detour[i]:
                    dxu[:, i] = to_waypoint[:, k]
                    fresh = True
                    if moved > stuck_distance:
                        detour[i] = False
                    elif step - timers[i] > stuck_steps:
                        waypoints[:, i] = nearby(x[:, i])
                        timers[i] = step
                elif step - timers[i] > stuck_steps and moved < stuck_distance:
                    detour[i] = True
                    waypoints[:, i] = nearby(x[:, i])
                    timers[i] = step
                elif moved > stuck_distance:
                    timers[i] = step
                    anchors[:, i] = x[:, i].copy()
                else:
                    fresh = True
                    if goal_speed[k] <= 0.1:
                        timers[i] = step
                        anchors[:, i] = x[:, i].copy()
            step += 1
            self.set_velocities(np.arange(N), barrier(dxu, x))
            self.step()
        print("At initial conditions... Starting Experiment")
        if label is not None:
            label.remove()

    def get_poses(self) -> NDArray[np.floating]:
        """The robots' poses 3 x N ``[x; y; theta]`` as the overhead camera
        sees them; once per ``step()``."""
        assert not self._checked_poses_already, "Can only call get_poses() once per call of step()!"
        self._called_step_already = False
        self._checked_poses_already = True
        return self._poses.copy()

    def step(self) -> None:
        """Sends the commands to the twin and advances one time step."""
        assert not self._called_step_already, "Make sure you call get_poses before calling step()!"
        self._called_step_already = True
        self._checked_poses_already = False
        self._iteration += 1
        obs = self._link.step(self._velocities, self.initializing)
        self._observe(obs)
        self._draw(self._iteration)

    def debug(self) -> None:
        """Prints the testbed's verdict: the twin's end-of-run checks, in the
        words of the simulator's ``debug()``."""
        if self._figure_link is not None:
            self._figure_link.maybe_send(self._iteration, force=True)
        verdict = self._link.verdict()
        print(verdict["text"], end="")
