"""The command line, ``geofence-mujoco``: one module per subcommand group."""

from geofence_mujoco.cli.main import main

__all__ = ["main"]
