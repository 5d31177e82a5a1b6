"""Six robots swap places in pairs with the classic (v1) API: the
unicycle barrier certificate with a boundary, the hybrid pose controller,
``call_at_scripts_end()``, and the final poses saved with ``np.savez``.
"""

import numpy as np

import rps.robotarium as robotarium
from rps.utilities.barrier_certificates import create_unicycle_barrier_certificate_with_boundary
from rps.utilities.controllers import create_hybrid_unicycle_pose_controller
from rps.utilities.misc import at_pose

N = 6
xs = np.linspace(-1.0, 1.0, 3)
initial = np.vstack([np.concatenate([xs, xs]), np.concatenate([np.full(3, -0.6), np.full(3, 0.6)]),
                     np.concatenate([np.full(3, np.pi / 2), np.full(3, -np.pi / 2)])])
goals = np.vstack([initial[0], -initial[1], -initial[2]])

r = robotarium.Robotarium(N, False, False, initial)
barrier = create_unicycle_barrier_certificate_with_boundary()
controller = create_hybrid_unicycle_pose_controller()

x = r.get_poses()
r.step()
steps = 0
while np.size(at_pose(x, goals)) != N and steps < 3000:
    x = r.get_poses()
    dxu = barrier(controller(x, goals), x)
    r.set_velocities(np.arange(N), dxu)
    r.step()
    steps += 1

np.savez("final.npz", poses=x, steps=steps)
r.call_at_scripts_end()
