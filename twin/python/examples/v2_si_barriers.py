"""Ten robots drive to goals across the arena under single-integrator
barrier certificates (V2 API), and save their trajectory.

Run it in the twin: ``twin run twin/python/examples/v2_si_barriers.py``.
The goals swap robots across the arena's centre, so every robot crosses
the others' paths: the barrier certificates keep them apart. The poses of
every step are saved to ``poses.npy`` (the testbed returns such files as
data files).
"""

import numpy as np

import rps.robotarium as robotarium
from rps.utilities.barrier_certificates import create_si_barrier_certificate_with_boundary
from rps.utilities.controllers import create_si_position_controller
from rps.utilities.misc import create_at_position
from rps.utilities.transformations import create_si_to_uni_mapping

N = 10
ITERATIONS = 3000

# Robots on a circle, each going to the opposite point.
angles = np.linspace(0, 2 * np.pi, N, endpoint=False)
initial = np.vstack([0.8 * np.cos(angles), 0.8 * np.sin(angles), angles + np.pi])
goals = -initial[:2, :]

r = robotarium.Robotarium(number_of_robots=N, show_figure=False, initial_conditions=initial, sim_in_real_time=False)

si_barrier = create_si_barrier_certificate_with_boundary()
si_to_uni, uni_to_si_states = create_si_to_uni_mapping()
controller = create_si_position_controller()
at_position = create_at_position(position_error=0.05)

trajectory = np.zeros((ITERATIONS, 3, N))
for k in range(ITERATIONS):
    x = r.get_poses()
    trajectory[k] = x
    x_si = uni_to_si_states(x)
    # Go back and forth: swap goals once everyone has arrived.
    if at_position(x_si, goals)[0]:
        goals = -goals
    dxi = controller(x_si, goals)
    dxi = si_barrier(dxi, x_si)
    r.set_velocities(np.arange(N), si_to_uni(dxi, x))
    r.step()

np.save("poses.npy", trajectory)
r.debug()
