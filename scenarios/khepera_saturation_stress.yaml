# Saturation stress: on a tight 0.5 m orbit at 0.74 m/s the outer wheel would need
# v + (d_w / 2) v / r_d = 0.818 m/s in steady state, above the Khepera's 0.814 m/s, so the
# wheels sit at their limit for most of the run. `scale` keeps the commanded curvature.
name: khepera_saturation_stress
backend: physics
duration: 40.0
geometry:
  orbit: {center: [0.0, 0.0], radius: 0.5, direction: ccw}
  fence: {center: [0.25, 0.0], radius: 0.95}
robot:
  start: {x: -0.55, y: -0.3, heading_deg: -70.0}
  speed: 0.74
  wheel_speed_limit: 0.814
  saturation: scale
controller:
  kappa: 0.02
  root: small
  rate_hz: 100
video: {enabled: true, fps: 30, width: 1280, height: 720}
