# Steps a little, then writes junk on the twin's socket.
import os
import numpy as np
import rps.robotarium as robotarium

r = robotarium.Robotarium(number_of_robots=2, show_figure=False, skip_initialization=True,
                          initial_conditions=np.array([[-0.5, 0.5], [0.0, 0.0], [0.0, 0.0]]))
for k in range(5):
    r.get_poses()
    r.set_velocities(np.arange(2), np.array([[0.1, 0.1], [0.0, 0.0]]))
    r.step()
os.write(int(os.environ["TWIN_LINK_FD"]), b"\x05\x00\x00\x00\x77junk")
import time
time.sleep(30)
