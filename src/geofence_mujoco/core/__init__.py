"""The mathematics of the paper, pure numpy: the Möbius map and geometry, the control law, the
feasible set, the Theorem ``thm6`` bounds, the wheel mapping and saturation, the barrier-free
baseline and the paper's equation labels.

Nothing here imports MuJoCo, dm_control, a renderer or does I/O (``tests/test_layers.py``).
"""
