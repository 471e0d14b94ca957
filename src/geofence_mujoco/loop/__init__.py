"""The closed loop of a run: measure (noise, latency), command, saturate the wheels, advance the plant.

``closed_loop`` steps the loop on ready-made parts; ``controller`` is the interface every
controller answers (the paper's law, the baseline, and ``robust``: the Möbius law behind the
robust layer); ``assembly`` builds the parts from a scenario; ``prealign`` is the in-place
turn to a feasible heading, ``sensing`` the pose sensor and ``kinematic`` the ideal unicycle.
"""
