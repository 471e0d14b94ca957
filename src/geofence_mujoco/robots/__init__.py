"""The robots: presets (Khepera IV, e-puck, TurtleBot3 Burger) with their real numbers, and the
drive facts the robust layer uses (slip time, gain limit, lag) per backend and robot.
"""
