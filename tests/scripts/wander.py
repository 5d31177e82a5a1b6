# Four robots drive to random goals (numpy's global generator, which the
# twin seeds per run) under the V2 unicycle barrier.
import numpy as np
import rps.robotarium as robotarium
from rps.utilities.barrier_certificates import create_uni_barrier_certificate_with_boundary
from rps.utilities.controllers import create_pose_controller_hybrid
from rps.utilities.misc import generate_random_poses

N = 4
start = np.array([[-0.6, -0.2, 0.2, 0.6], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
goals = generate_random_poses(N, spacing=0.4, width=2.0, height=1.2)
r = robotarium.Robotarium(number_of_robots=N, show_figure=False, initial_conditions=start,
                          skip_initialization=True, sim_in_real_time=False)
controller = create_pose_controller_hybrid()
barrier = create_uni_barrier_certificate_with_boundary()
for k in range(200):
    x = r.get_poses()
    r.set_velocities(np.arange(N), barrier(controller(x, goals), x))
    r.step()
print("goals", np.round(goals, 6).tolist())
r.debug()
