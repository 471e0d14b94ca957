# The Khepera IV experiment of Singh & Jain, Section 7 ("Experimental Results"): the fence of
# Example example_1 read in metres (centre (0.5, 0), radius sqrt(5/2)), orbit radius 1 m,
# v = 0.5 m/s, start (-0.27, -1.15) m at -30 deg, wheel limit 0.814 m/s, root alpha_s.
# The paper does not print the experiment's kappa; its simulation value 0.02 is used.
name: khepera_experiment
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
  position_noise_std: 0.0
  heading_noise_std_deg: 0.0
  seed: 0
video: {enabled: true, fps: 30, width: 1280, height: 720}
