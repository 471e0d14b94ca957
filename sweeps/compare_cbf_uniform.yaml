# The Möbius law against the field's standard CBF-QP filter (README "The CBF-QP comparison
# law"), paired: the same starts, noise seeds and plant for the four rows, on the PHYSICS
# backend with 2 mm / 0.5 deg motion-capture noise, 30 s runs. Starts: a position uniform over
# the fence disc and a heading uniform over [-180, 180) deg.
# A start a law cannot take (outside its feasible set) is counted as infeasible for that row.
# Three geometries: the Khepera experiment, a general-position one (khepera_general_cw's circles,
# root alpha_l, clockwise), and a small fence whose orbit lies 8 cm inside it.
#
#   geofence-mujoco sweep sweeps/compare_cbf_uniform.yaml
version: 1
name: compare_cbf_uniform
base: ../scenarios/khepera_experiment.yaml
seed: 20261219
samples: 167
paired: true
set:
  duration: 30.0
  robot.speed: 0.5
  robot.saturation: scale
  controller.kappa: 0.2
  sensors.position_noise_std: 0.002
  sensors.heading_noise_std_deg: 0.5
grid:
  geometry:
    experiment: {geometry.fence.radius: 1.5811388300841898}
    general: {geometry.orbit.center: [0.4, 0.3], geometry.orbit.radius: 0.7, geometry.orbit.direction: cw,
              geometry.fence.center: [0.15, 0.6], geometry.fence.radius: 1.3, controller.root: large}
    small_fence: {geometry.fence.center: [0.3, 0.0], geometry.fence.radius: 1.38}
  law:
    mobius_robust: {controller.law: mobius, controller.robust.enabled: true}
    mobius_paper: {controller.law: mobius, controller.robust.enabled: false}
    cbf_robust: {controller.law: cbf, controller.robust.enabled: true}
    cbf_bare: {controller.law: cbf, controller.robust.enabled: false}
random:
  sensors.seed: {integers: [0, 2147483647]}
start:
  position: {region: disc, margin: 0.0}
  heading: uniform
groups:
  - [law]
  - [geometry, law]
