# Long-horizon row of the containment evidence (README "Containment in the physical loop"):
# 300 s physics runs, robust layer against the paper's law on the same starts, kappa 0.2 (the
# gain where the paper's law limit-cycles), motion-capture noise, v = 0.5 m/s.
#
#   geofence-mujoco sweep sweeps/containment_long.yaml
version: 1
name: containment_long
base: ../scenarios/khepera_experiment.yaml
seed: 20261215
samples: 400
paired: true
set:
  duration: 300.0
  robot.saturation: scale
  controller.kappa: 0.2
  sensors.position_noise_std: 0.002
  sensors.heading_noise_std_deg: 0.5
grid:
  law:
    robust: {controller.robust.enabled: true}
    paper: {controller.robust.enabled: false}
random:
  sensors.seed: {integers: [0, 2147483647]}
start:
  position: {region: disc, margin: 0.0}
  heading: feasible
  redraw: 1000
groups:
  - [law]
