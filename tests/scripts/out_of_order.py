# Sends a STEP before creating its Robotarium.
import numpy as np
from rps._link import Link

Link.get().step(np.zeros((2, 3)), False)
print("not reached")
