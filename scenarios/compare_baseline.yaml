# Möbius law vs the barrier-free baseline from the same start near the fence: the
# baseline (controller.law: baseline, |e| time constant 2 / (v k) = 4 s) swings out
# through the fence on its way to the orbit, the Möbius law (alpha_s) does not.
# Run both with `geofence-mujoco compare scenarios/compare_baseline.yaml`.
name: compare_baseline
backend: physics
duration: 30.0
geometry:
  orbit: {center: [0.0, 0.0], radius: 1.0, direction: ccw}
  fence: {center: [0.5, 0.0], radius: 1.5811388300841898}
robot:
  start: {x: 1.30, y: 1.266, heading_deg: 144.0}
  speed: 0.5
  wheel_speed_limit: 0.814
controller:
  kappa: 0.02
  root: small
  rate_hz: 100
  baseline_gain: 1.0
video: {enabled: true, fps: 30, width: 1280, height: 720}
