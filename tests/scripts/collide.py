# Two robots drive into each other again and again without any barrier: in a
# world without the twin's online barriers they collide in every run.
import numpy as np
import rps.robotarium as robotarium

start = np.array([[-0.2, 0.2], [0.0, 0.0], [0.0, np.pi]])
r = robotarium.Robotarium(number_of_robots=2, show_figure=False, initial_conditions=start,
                          skip_initialization=True, sim_in_real_time=False)
for k in range(90):
    r.get_poses()
    v = 0.2 if (k // 30) % 2 == 0 else -0.2
    r.set_velocities(np.arange(2), np.array([[v, v], [0.0, 0.0]]))
    r.step()
r.debug()
