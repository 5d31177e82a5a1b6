# Creates its robots, then waits forever.
import time
import numpy as np
import rps.robotarium as robotarium

r = robotarium.Robotarium(number_of_robots=2, show_figure=False, skip_initialization=True,
                          initial_conditions=np.array([[-0.5, 0.5], [0.0, 0.0], [0.0, 0.0]]))
print("hanging", flush=True)
time.sleep(100000)
