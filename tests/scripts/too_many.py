# Asks for more robots than the testbed's chargers hold (V2 starts its
# robots on 22 charger slots).
import rps.robotarium as robotarium

r = robotarium.Robotarium(number_of_robots=30, show_figure=False)
