"""``python -m geofence_mujoco``."""

import sys

from geofence_mujoco.cli.app import main

sys.exit(main())
