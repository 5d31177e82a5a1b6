# Runs and exits without calling debug().
import numpy as np
import rps.robotarium as robotarium

r = robotarium.Robotarium(number_of_robots=2, show_figure=False, skip_initialization=True,
                          initial_conditions=np.array([[-0.5, 0.5], [0.0, 0.0], [0.0, 0.0]]))
for k in range(30):
    r.get_poses()
    r.set_velocities(np.arange(2), np.array([[0.05, 0.05], [0.0, 0.0]]))
    r.step()
print("done without debug")
