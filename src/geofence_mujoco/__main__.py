"""``python -m geofence_mujoco``."""

import sys

from geofence_mujoco.cli import main

sys.exit(main())
