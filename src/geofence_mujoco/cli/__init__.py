"""The command line, ``geofence-mujoco``: one module per subcommand group."""

from geofence_mujoco.cli.app import main

__all__ = ["main"]
