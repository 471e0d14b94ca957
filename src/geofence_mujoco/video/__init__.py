"""Headless (EGL) MP4 rendering of runs: frames, HUD, parallel rendering, H.264 encoding.

Import :func:`geofence_mujoco.video.pipeline.render_video` explicitly: this package's
``__init__`` stays empty so that :mod:`geofence_mujoco.video.frames` can be used without
importing MuJoCo.
"""
