"""MuJoCo side of the project: the Khepera IV entity and the per-scenario arena.

Only this subpackage (and the simulation loop built on it) imports ``mujoco`` or ``dm_control``;
the mathematics modules stay free of both.
"""
