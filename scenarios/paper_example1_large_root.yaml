# Section 7 simulation of Singh & Jain: Example example_1 (lambda = 1/2, mu = sqrt(5/2)),
# ideal unicycle, v = 1, kappa = 0.02, start (-0.9, -0.6653), heading -60 deg, root alpha_l.
name: paper_example1_large_root
backend: kinematic
duration: 80.0
geometry:
  orbit: {center: [0.0, 0.0], radius: 1.0, direction: ccw}
  fence: {center: [0.5, 0.0], radius: 1.5811388300841898}
robot:
  start: {x: -0.9, y: -0.6653, heading_deg: -60.0}
  speed: 1.0
  wheel_speed_limit: .inf    # the paper's ideal unicycle: no wheel limit
controller:
  robust: {enabled: false}   # the paper's law as printed (Section 7 numbers)
  kappa: 0.02
  root: large
  rate_hz: 1000
video: {enabled: false}
