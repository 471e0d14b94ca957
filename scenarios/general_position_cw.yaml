# General position, clockwise, ideal unicycle: neither circle at the origin and the centre
# offset along a diagonal, so the standard-form rotation and scaling are exercised.
# kappa = 0.02 gives a barrier time constant 2 delta_T^2 / kappa of 4.4 s (see `check`).
name: general_position_cw
backend: kinematic
duration: 60.0
geometry:
  orbit: {center: [1.5, -0.8], radius: 0.6, direction: cw}
  fence: {center: [1.2, -0.45], radius: 1.25}
robot:
  start: {x: 1.9, y: -1.3, heading_deg: -135.0}
  speed: 0.3
  wheel_speed_limit: 0.814
controller:
  kappa: 0.02
  root: small
  rate_hz: 100
video: {enabled: false}
