# Asks for more robots than the testbed has.
import rps.robotarium as robotarium

r = robotarium.Robotarium(number_of_robots=60, show_figure=False)
