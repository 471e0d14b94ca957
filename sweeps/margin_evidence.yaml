# Evidence for the sampled-data margin (README "The margin"): the robust layer against the
# paper's law as printed, on the PHYSICS backend, from the very same starts (paired), drawn as
# in containment.yaml (a position uniform over the fence disc, a heading uniform inside the
# PAPER's window |E(0)| < delta_T), under 2 mm / 0.5 deg motion-capture noise. The robust
# layer refuses the starts outside its window delta' (counted as infeasible, not run): the
# share it accepts is the margin's cost.
#
#   geofence-mujoco sweep sweeps/margin_evidence.yaml
version: 1
name: margin_evidence
base: ../scenarios/khepera_experiment.yaml
seed: 20261217
samples: 167
paired: true
set:
  duration: 60.0
  robot.saturation: scale
  sensors.position_noise_std: 0.002
  sensors.heading_noise_std_deg: 0.5
grid:
  law:
    robust: {controller.robust.enabled: true}
    paper: {controller.robust.enabled: false}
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
