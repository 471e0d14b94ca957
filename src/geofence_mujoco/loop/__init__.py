"""The closed loop of a run: measure (noise, latency), command (the law, the robust layer,
pre-alignment), saturate the wheels, advance the plant; and the ideal unicycle plant.
"""
