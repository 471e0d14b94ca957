# Evidence for the local sampled-data margin (docs/evidence.md, "The local margin"): the robust
# layer with controller.robust.local_margin: true on the PHYSICS backend, from the very same
# starts and noise seeds as margin_evidence.yaml (the same seed, samples and grid of kappa and
# speed; its paper row is left out), under 2 mm / 0.5 deg motion-capture noise. The local
# margin acts only on the starts the global margin refuses; the starts it refuses too are
# counted as infeasible, not run.
#
#   geofence-mujoco sweep sweeps/margin_evidence_local.yaml --executor local
version: 1
name: margin_evidence_local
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
