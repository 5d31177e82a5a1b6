"""Four robots drive to goals drawn on the Robotarium's figure (V2 API):
goal markers and labels on ``r._axes_handle``, a trail that grows every step,
and the figure saved at the end.

In the twin the figure is a real (headless) matplotlib figure; what the
script draws on it appears in the run's video on the arena, as the testbed's
projector shows it.
"""

import numpy as np

import rps.robotarium as robotarium
from rps.utilities.barrier_certificates import create_uni_barrier_certificate_with_boundary
from rps.utilities.controllers import create_pose_controller_hybrid
from rps.utilities.misc import create_at_pose, determine_font_size

N = 4
goals = np.array([[-1.0, 1.0, 1.0, -1.0], [0.5, 0.5, -0.5, -0.5], [0.0, np.pi / 2, np.pi, -np.pi / 2]])
initial = np.array([[1.0, -1.0, -1.0, 1.0], [-0.5, -0.5, 0.5, 0.5], [np.pi, 0.0, 0.0, np.pi]])

r = robotarium.Robotarium(number_of_robots=N, show_figure=True, initial_conditions=initial, sim_in_real_time=False)

font = determine_font_size(r, 0.08)
for i in range(N):
    r._axes_handle.scatter(goals[0, i], goals[1, i], s=400, marker="*", color=r.robot_colormap()(i), zorder=-1)
    r._axes_handle.text(goals[0, i], goals[1, i] + 0.12, f"goal {i}", fontsize=font, ha="center")
(trail,) = r._axes_handle.plot([], [], "r--", linewidth=2)

controller = create_pose_controller_hybrid()
barrier = create_uni_barrier_certificate_with_boundary()
at_pose = create_at_pose()

xs, ys = [], []
x = r.get_poses()
r.step()
steps = 0
while not at_pose(x, goals)[0] and steps < 2000:
    x = r.get_poses()
    xs.append(x[0, 0])
    ys.append(x[1, 0])
    if steps % 10 == 0:
        trail.set_data(xs, ys)
    dxu = barrier(controller(x, goals), x)
    r.set_velocities(np.arange(N), dxu)
    r.step()
    steps += 1

r._fig.savefig("arena.png")
np.savetxt("robot0_path.csv", np.column_stack([xs, ys]), delimiter=",", header="x_m,y_m")
print(f"reached the goals after {steps} steps")
r.debug()
