# General position, clockwise, on the physics backend: orbit and fence centres off the
# origin and off the axes, larger root alpha_l (obstacle-avoidance form), kappa chosen for a
# barrier time constant 2 delta_T^2 / kappa of about 5 s (see `check`).
name: khepera_general_cw
backend: physics
duration: 30.0
geometry:
  orbit: {center: [0.4, 0.3], radius: 0.7, direction: cw}
  fence: {center: [0.15, 0.6], radius: 1.3}
robot:
  start: {x: 0.9, y: -0.3, heading_deg: -140.0}
  speed: 0.4
  wheel_speed_limit: 0.814
  saturation: turn_priority
controller:
  kappa: 0.7
  root: large
  rate_hz: 100
video: {enabled: true, fps: 30, width: 1280, height: 720, layout: pip}
