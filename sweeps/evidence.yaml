# Evidence table for the README: containment of the Khepera IV experiment geometry
# (scenarios/khepera_experiment.yaml) on the PHYSICS backend, 30 s per run, from random
# feasible starts: a position uniform over the fence disc and a heading uniform inside the
# Möbius feasible window |E(0)| < delta_T there (a position with no feasible heading is
# redrawn; the redraws are counted in the report). The baseline rows use the alpha_s
# feasible set, and every grid cell sees the same 1000 starts and sensor seeds
# (paired: true), so rows differ only by controller, saturation strategy and noise.
#
#   geofence-mujoco sweep sweeps/evidence.yaml   # 18 cells x 334 = 6012 runs; every README row (law x noise, law, saturation) aggregates >= 1002
#   geofence-mujoco sweep sweeps/evidence.yaml --set samples=2 --out /tmp/evidence-check
version: 1
name: evidence
base: ../scenarios/khepera_experiment.yaml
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
