# Whole-body containment: the controller shrinks the fence by the Khepera's body radius
# (0.1408 m / 2), so the whole 14 cm disc, not only its centre, stays inside the fence.
# With the shrunk fence the paper's start heading (-30 deg) is no longer feasible (window
# about [-28.6, -20.8] deg): the robot first turns in place to the best heading.
name: khepera_whole_body
backend: physics
duration: 40.0
geometry:
  orbit: {center: [0.0, 0.0], radius: 1.0, direction: ccw}
  fence: {center: [0.5, 0.0], radius: 1.5811388300841898}
robot:
  start: {x: -0.27, y: -1.15, heading_deg: -30.0}
  speed: 0.5
  wheel_speed_limit: 0.814
  body_radius: 0.0704
  prealign: true
controller:
  kappa: 0.005             # barrier time constant 2 delta_T^2 / kappa = 1.9 s
  root: small
  rate_hz: 100
  fence_margin: 0.0704
video: {enabled: true, fps: 30, width: 1280, height: 720}
