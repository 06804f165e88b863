import os

# Offscreen rendering without a display; set before mujoco is imported.
os.environ.setdefault("MUJOCO_GL", "egl")
# The sweep test starts a Ray head with token authentication off. Ray reads the
# mode when it is imported (2.61 had the driver keep tokens on when the variable was
# set later, in the test, and refuse the head); set before anything imports ray.
os.environ.setdefault("RAY_AUTH_MODE", "disabled")
