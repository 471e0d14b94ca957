"""The interactive MuJoCo viewer (``geofence-mujoco view``): the same closed loop, live."""
