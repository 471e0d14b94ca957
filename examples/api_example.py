"""The Python API in ten lines: load, check, run, read the log (docs/python-api.md)."""

import geofence_mujoco as gm

scenario = gm.load_scenario("scenarios/khepera_experiment.yaml", ["duration=10"])
check = gm.check(scenario)
window = ", ".join(f"[{lo:.1f}, {hi:.1f}]" for lo, hi in check.heading_window_deg)
print(f"delta_T {check.delta_T:.4f}, feasible {check.feasible}, heading window {window} deg")
result = gm.run(scenario)  # out="runs/x" writes the run folder too
summary = result.summary
print(f"contained {summary.contained}, min fence margin {summary.min_fence_margin_m:.4f} m")
print(f"{len(result.log['t'])} control steps, last orbit error {result.log['orbit_error_m'][-1]:+.4f} m")
