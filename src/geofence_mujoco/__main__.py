"""``python -m geofence_mujoco``."""

import sys

from geofence_mujoco.cli.main import main

sys.exit(main())
