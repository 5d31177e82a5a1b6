# Asks the twin itself for more robots than it runs (past the package's
# own checks).
import numpy as np
from rps._link import Link

poses = np.vstack([np.linspace(-1.5, 1.5, 51), np.zeros(51), np.zeros(51)])
Link.get().init(51, poses, poses, False, False, None, False, False)
