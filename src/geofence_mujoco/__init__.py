"""Möbius-transformation geofence control (Singh & Jain) on a simulated Khepera IV.

The maths (:mod:`geometry`, :mod:`control`, :mod:`feasibility`, :mod:`bounds`,
:mod:`wheels`, :mod:`sensing`, :mod:`kinematic`) imports numpy only; MuJoCo, dm_control,
rendering and the CLI sit on top of it.
"""

__version__ = "0.1.0"
