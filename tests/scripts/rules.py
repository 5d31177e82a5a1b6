# Breaks the get_poses/step rules, catching each assertion.
import numpy as np
import rps.robotarium as robotarium

r = robotarium.Robotarium(number_of_robots=1, show_figure=False, skip_initialization=True,
                          initial_conditions=np.array([[0.0], [0.0], [0.0]]))
try:
    r.step()
except AssertionError as e:
    print("step first:", e)
r.get_poses()
try:
    r.get_poses()
except AssertionError as e:
    print("twice:", e)
r.step()
r.debug()
