# margin_evidence_local.yaml with every robot settled on its contacts for 0.2 s before t = 0
# (physics.settle; docs/evidence.md, "The launch"): the same starts, noise seeds and laws, so
# the two sweeps differ only in how the robot leaves rest.
#
#   geofence-mujoco sweep sweeps/margin_evidence_local_settled.yaml --executor local
version: 1
name: margin_evidence_local_settled
base: ../scenarios/khepera_experiment.yaml
seed: 20261217
samples: 167
paired: true
set:
  duration: 60.0
  robot.saturation: scale
  sensors.position_noise_std: 0.002
  sensors.heading_noise_std_deg: 0.5
  physics.settle: 0.2
grid:
  law:
    robust_local: {controller.robust.enabled: true, controller.robust.local_margin: true}
  controller.kappa: [0.02, 0.2, 0.5]
  robot.speed: [0.5, 0.7]
random:
  sensors.seed: {integers: [0, 2147483647]}
start:
  position: {region: disc, margin: 0.0}
  heading: feasible
  redraw: 1000
groups:
  - [law]
  - [law, controller.kappa]
  - [law, robot.speed]
