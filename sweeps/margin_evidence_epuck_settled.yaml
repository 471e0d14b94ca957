# margin_evidence_epuck.yaml with every robot settled on its contacts for 0.2 s before t = 0
# (physics.settle; docs/evidence.md, the launch): the same starts and noise seeds, so the two
# sweeps differ only in how the robot leaves rest.
#
#   geofence-mujoco sweep sweeps/margin_evidence_epuck_settled.yaml
version: 1
name: margin_evidence_epuck_settled
base: ../scenarios/khepera_experiment.yaml
seed: 20261218
samples: 334
set:
  duration: 60.0
  robot.preset: epuck
  robot.wheel_speed_limit: null
  robot.speed: 0.0791
  robot.saturation: scale
  sensors.position_noise_std: 0.002
  sensors.heading_noise_std_deg: 0.5
  physics.settle: 0.2
grid:
  controller.kappa: [0.02, 0.2, 0.5]
random:
  sensors.seed: {integers: [0, 2147483647]}
start:
  position: {region: disc, margin: 0.0}
  heading: feasible
  redraw: 1000
groups:
  - [controller.kappa]
