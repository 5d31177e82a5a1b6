# Passes its verification, then misbehaves in the run: it looks at the run's
# seed (the remote testbed's tests submit it with seed 4242 or 4243), as a
# script may fail only on the hardware. 4242: it raises; 4243: it runs on
# and on (until it is cancelled).
import os
import numpy as np
import rps.robotarium as robotarium

seed = os.environ.get("TWIN_SEED")
r = robotarium.Robotarium(number_of_robots=2, show_figure=False,
                          initial_conditions=np.array([[-0.3, 0.3], [0.0, 0.0], [0.0, 0.0]]),
                          skip_initialization=True, sim_in_real_time=False)
k = 0
while k < 30 or seed == "4243":
    r.get_poses()
    r.set_velocities(np.arange(2), np.zeros((2, 2)))
    r.step()
    k += 1
if seed == "4242":
    raise RuntimeError("the robots are not where the script expected")
r.debug()
