# Drives for a while, then divides by zero.
import numpy as np
import rps.robotarium as robotarium

r = robotarium.Robotarium(number_of_robots=3, show_figure=False, skip_initialization=True,
                          initial_conditions=np.array([[-0.5, 0.0, 0.5], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]))
for k in range(60):
    r.get_poses()
    r.set_velocities(np.arange(3), np.array([[0.1, 0.1, 0.1], [0.0, 0.0, 0.0]]))
    r.step()
print("about to fail")
1 / 0
