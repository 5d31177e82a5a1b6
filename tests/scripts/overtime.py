# Steps far longer than the declared duration.
import numpy as np
import rps.robotarium as robotarium

r = robotarium.Robotarium(number_of_robots=1, show_figure=False, skip_initialization=True,
                          initial_conditions=np.array([[0.0], [0.0], [0.0]]))
for k in range(100000):
    r.get_poses()
    r.set_velocities(np.arange(1), np.array([[0.0], [0.5]]))
    r.step()
