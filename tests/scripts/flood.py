# Prints far more than the log keeps.
import sys
import rps.robotarium  # noqa: F401  (the package, as any script)

line = "x" * 1023 + "\n"
while True:
    sys.stdout.write(line)
