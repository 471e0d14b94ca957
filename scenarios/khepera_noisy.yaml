# The Khepera experiment with a realistic motion-capture error: 2 mm position noise per axis,
# 0.5 deg heading noise and one control step (10 ms) of latency.
name: khepera_noisy
backend: physics
duration: 40.0
geometry:
  orbit: {center: [0.0, 0.0], radius: 1.0, direction: ccw}
  fence: {center: [0.5, 0.0], radius: 1.5811388300841898}
robot:
  start: {x: -0.27, y: -1.15, heading_deg: -30.0}
  speed: 0.5
  wheel_speed_limit: 0.814
  saturation: clip
controller:
  kappa: 0.02
  root: small
  rate_hz: 100
sensors:
  position_noise_std: 0.002
  heading_noise_std_deg: 0.5
  latency_steps: 1
  seed: 7
video: {enabled: true, fps: 30, width: 1280, height: 720}
