# The paper's law on the first 100 paired starts of every cell of sweeps/containment.yaml
# (same seed, same paired draws, so the same starts and noise seeds as that sweep's samples
# 0-99). The paper half of sweeps/containment.yaml itself (250 per cell) did not fit the time
# of the session that made the committed reports; this is its paired subset.
#
#   geofence-mujoco sweep sweeps/containment_paper.yaml
version: 1
name: containment_paper
base: ../scenarios/khepera_experiment.yaml
seed: 20261214
samples: 100
paired: true
set:
  controller.robust.enabled: false
  duration: 60.0
  robot.saturation: scale
grid:
  controller.kappa: [0.02, 0.2, 0.5]
  robot.speed: [0.5, 0.7]
  noise:
    none: {sensors.position_noise_std: 0.0, sensors.heading_noise_std_deg: 0.0}
    2mm_0.5deg: {sensors.position_noise_std: 0.002, sensors.heading_noise_std_deg: 0.5}
random:
  sensors.seed: {integers: [0, 2147483647]}
start:
  position: {region: disc, margin: 0.0}
  heading: feasible
  redraw: 1000
groups:
  - [controller.kappa]
  - [robot.speed]
  - [noise]
  - [controller.kappa, robot.speed, noise]
