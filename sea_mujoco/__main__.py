import sys

from sea_mujoco.cli import main

sys.exit(main())
