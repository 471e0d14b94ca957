# Companion of evidence.yaml on the saturation-stress geometry
# (scenarios/khepera_saturation_stress.yaml: a 0.5 m orbit at 0.74 m/s, where the outer
# wheel needs more than its 0.814 m/s limit). On the experiment geometry of evidence.yaml
# the wheels rarely reach their limit (0.0 % of steps in most runs of a 54-run check; a few
# % for starts close to the fence), so its three saturation rows differ little; here a
# wheel is at its limit for about 50-95 % of the steps and the strategies differ.
# Same design otherwise: physics, 30 s, random feasible starts, paired, 18 cells x 334 runs.
#
#   geofence-mujoco sweep sweeps/evidence_saturation.yaml
version: 1
name: evidence_saturation
base: ../scenarios/khepera_saturation_stress.yaml
seed: 20240601
samples: 334
paired: true
set:
  controller.robust.enabled: false   # the first release's table: the paper's law as printed
  duration: 30.0
grid:
  controller:
    mobius_alpha_s: {controller.law: mobius, controller.root: small}
    mobius_alpha_l: {controller.law: mobius, controller.root: large}
    baseline: {controller.law: baseline, controller.root: small}
  robot.saturation: [clip, scale, turn_priority]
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
  - [controller]
  - [robot.saturation]
  - [noise]
  - [controller, noise]
  - [controller, robot.saturation, noise]
