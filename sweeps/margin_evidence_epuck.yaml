# Evidence for the sampled-data margin on the epuck preset (README "The margin"): the robust
# layer on the PHYSICS backend, the Khepera experiment's geometry, the forward speed scaled
# to the preset's wheel limit as 0.5 m/s is to the Khepera's 0.814 m/s, 2 mm / 0.5 deg
# noise, starts drawn as in margin_evidence.yaml.
#
#   geofence-mujoco sweep sweeps/margin_evidence_epuck.yaml
version: 1
name: margin_evidence_epuck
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
