# A small experiment for the remote testbed's tests: it reads its goals from
# an extra file next to it, drives there under the V2 barrier and saves its
# poses (a data file the service returns).
import numpy as np
import rps.robotarium as robotarium
from rps.utilities.barrier_certificates import create_uni_barrier_certificate_with_boundary
from rps.utilities.controllers import create_pose_controller_hybrid

goals = np.loadtxt("goals.csv", delimiter=",")
N = goals.shape[1]
start = np.array([[-0.5, 0.0, 0.5], [-0.3, -0.3, -0.3], [1.57, 1.57, 1.57]])
r = robotarium.Robotarium(number_of_robots=N, show_figure=False, initial_conditions=start,
                          skip_initialization=True, sim_in_real_time=False)
controller = create_pose_controller_hybrid()
barrier = create_uni_barrier_certificate_with_boundary()
poses = []
for k in range(150):
    x = r.get_poses()
    poses.append(x.copy())
    r.set_velocities(np.arange(N), barrier(controller(x, goals), x))
    r.step()
np.save("poses.npy", np.array(poses))
print("saved", len(poses), "poses")
r.debug()
