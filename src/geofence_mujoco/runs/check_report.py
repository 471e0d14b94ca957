"""The a-priori figures of a scenario, as printed by ``geofence-mujoco check``."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from geofence_mujoco.config.schema import DIMENSION_KEYS, Scenario
from geofence_mujoco.core.bounds import thm6_bounds
from geofence_mujoco.core.cbf import heading_window as cbf_heading_window
from geofence_mujoco.core.cbf import is_feasible_start, turn_rate_bound_radps
from geofence_mujoco.core.feasibility import heading_window
from geofence_mujoco.core.wheels import turn_rate_range_radps
from geofence_mujoco.loop.assembly import (
    MARGIN_KEYS,
    ROBUST_PARTS,
    RobustSetup,
    cbf_setup,
    in_local_band,
    make_cbf_law,
    make_law,
    robust_setup,
    start_pose,
)
from geofence_mujoco.loop.local_margin import DEFAULT_ALLOWANCE
from geofence_mujoco.loop.local_margin import HORIZON_S as LOCAL_HORIZON_S
from geofence_mujoco.loop.robust import MAX_GAIN_HORIZON, NOISE_SIGMAS, MarginTerms
from geofence_mujoco.robots.layout import slide_accel_mps2, tip_accel_mps2
from geofence_mujoco.robots.presets import PRESETS
from geofence_mujoco.runs.resources import describe_need, estimate_run
from geofence_mujoco.runs.results import CheckResult


def barrier_time_constant(delta: float, kappa: float, max_gain: float = math.inf) -> float:
    """2 / min(kappa / delta^2, max_gain): the decay time of |E| near the orbit [s].

    From eq. ``error_transformed_plane_dot`` with eq. ``control_law_transformed``,
    E_dot = -g <E, e^{i gamma}> e^{i gamma} with g = kappa / (delta^2 - |E|^2): E shrinks along
    the turning heading at rate g, on average half of it over a turn. It describes the
    component of E along e^{i gamma} only; the robust layer's gain cap bounds g.
    """
    return 2.0 / min(kappa / (delta * delta), max_gain)


KAPPA_NOTE = (
    "kappa acts in the transformed plane: the same kappa behaves differently for every "
    "geometry; kappa: auto picks it from the plant's gain limit, or choose kappa = 2 delta^2 / tau"
)


def body_warnings(scenario: Scenario) -> list[str]:
    """What ``check`` can tell in advance about the body disc (``body_contained``), on either
    backend: a body that crosses the fence line at the start, or that cannot fit between the
    orbit and the fence, where the robot is meant to settle."""
    geo, radius = scenario.geometry, scenario.robot.dimensions.body_radius_m
    fence_c = complex(*geo.fence.center)
    gap = geo.fence.radius - abs(fence_c - complex(*geo.orbit.center)) - geo.orbit.radius
    start = scenario.robot.start
    start_margin = geo.fence.radius - abs(complex(start.x, start.y) - fence_c)
    warnings = []
    if radius >= start_margin:
        warnings.append(
            f"the body disc (radius {radius:g} m) crosses the fence at the start, {start_margin:.3g} m "
            "inside it: body_contained will be false from the first step"
        )
    if radius >= gap:
        warnings.append(
            f"the body disc (radius {radius:g} m) does not fit in the {gap:.3g} m gap between the orbit "
            "and the fence: on the orbit it crosses the fence (body_contained false)"
        )
    return warnings


def robot_warnings(scenario: Scenario) -> list[str]:
    """What ``check`` can tell in advance about the robot: its body against the fence
    (:func:`body_warnings`), and on physics a turn on the orbit whose sideways acceleration
    v^2 / r_d tips it over a wheel or makes its wheels slide, and plant facts (the robust
    layer's drive numbers) measured on other dimensions than the robot's: the preset's, when
    an explicit ``robot.*`` dimension differs from the preset's and no ``robot.plant_facts`` is
    named, or a facts file's, when its dimensions differ from the robot's. Every dimension
    counts: each changes what ``identify`` measures (body radius and wheel-speed limit too:
    the shell's mass and inertia, and the commands the measurement scales to the limit)."""
    if scenario.backend != "physics":
        return body_warnings(scenario)
    robot = scenario.robot
    dims = robot.dimensions
    accel = robot.speed**2 / scenario.geometry.orbit.radius
    warnings = body_warnings(scenario)
    preset_dims = dataclasses.asdict(PRESETS[robot.preset])
    given = dataclasses.asdict(dims)
    if robot.facts_file is None:
        changed = [
            key for key, field in DIMENSION_KEYS.items() if not math.isclose(given[field], preset_dims[field])
        ]
        if changed:
            warnings.append(
                f"the robust layer's plant facts are the {robot.preset} preset's, but robot."
                f"{', robot.'.join(changed)} {'differs' if len(changed) == 1 else 'differ'} from it; "
                "geofence-mujoco identify SCENARIO.yaml "
                "measures this robot's own (then name the file in robot.plant_facts)"
            )
    else:
        facts = robot.facts_file
        changed = [k for k, f in DIMENSION_KEYS.items() if not math.isclose(facts.dimensions[f], given[f])]
        changed += ["preset"] if facts.preset != robot.preset else []
        if changed:
            warnings.append(
                f"robot.plant_facts was measured on a {facts.preset} whose robot.{', robot.'.join(changed)} "
                f"{'differs' if len(changed) == 1 else 'differ'} from this robot's; "
                "run geofence-mujoco identify SCENARIO.yaml again"
            )
    if accel >= tip_accel_mps2(dims):
        warnings.append(
            f"the orbit's turn needs a sideways acceleration v^2/r_d = {accel:.3g} m/s^2; the robot tips "
            f"over a wheel at {tip_accel_mps2(dims):.3g} m/s^2 (the run will stop as tipped over)"
        )
    if accel >= slide_accel_mps2():
        warnings.append(
            f"the orbit's turn needs a sideways acceleration v^2/r_d = {accel:.3g} m/s^2; the wheels "
            f"slide at {slide_accel_mps2():.3g} m/s^2 (the robot cannot hold the orbit)"
        )
    return warnings


def margin_warnings(margin: MarginTerms | None) -> list[str]:
    """Where the sampled-data margin is not the bound it is meant to be (its two conditions)."""
    if margin is None:
        return []
    warnings = []
    if not margin.fits_wheels:
        warnings.append(
            f"the law may ask for {margin.law_turn_rate_max_radps:.3g} rad/s, the wheels give "
            f"{margin.wheel_turn_rate_max_radps:.3g} rad/s: a saturated command is outside the "
            "sampled-data margin's argument"
        )
    if not margin.condition_holds:
        warnings.append(
            f"g H = {margin.gain_horizon:.3g} > {MAX_GAIN_HORIZON:g}: one sampled correction can "
            "overshoot, so the margin's hold term is not a bound (turn controller.robust.gain_cap on)"
        )
    return warnings


def local_margin_warnings(scenario: Scenario, setup: RobustSetup) -> list[str]:
    """What ``controller.robust.local_margin: true`` does for this start, where it matters: nothing
    without a sampled margin; no margin for a start it was tried on; or a margin that rests on
    measured allowances (``loop.local_margin``)."""
    if not scenario.controller.robust.local_margin:
        return []
    if setup.margin is None:
        return [
            "controller.robust.local_margin is on but does nothing: no sampled margin is in force "
            "(controller.robust.enabled, controller.robust.sampled_margin, controller.law)"
        ]
    if setup.local is not None:
        allowance = DEFAULT_ALLOWANCE
        return [
            f"this start's margin is local ({setup.margin.total:.3g}, the global one "
            f"{setup.margin_global.total:.3g}): it rests on measured allowances "
            f"({allowance.tube_m:g} m tube, {allowance.band_time_factor:g} x band + "
            f"{allowance.band_time_extra_s:g} s), not a bound"
        ]
    if in_local_band(scenario, make_law(scenario, setup), setup.delta_robust):
        return [
            "the local margin gives this start none: its nominal path leaves no room below delta_T, "
            f"or does not fall to the global delta' within {LOCAL_HORIZON_S:g} s"
        ]
    return []


def run_warnings(scenario: Scenario) -> list[str]:
    """What ``run`` and ``compare`` print before a run: :func:`robot_warnings`,
    :func:`margin_warnings` and :func:`local_margin_warnings`."""
    setup = robust_setup(scenario)
    return robot_warnings(scenario) + margin_warnings(setup.margin) + local_margin_warnings(scenario, setup)


def a_priori(scenario: Scenario) -> CheckResult:
    """Roots, delta_T, |E(0)|, feasibility, heading window, the thm6 omega bound, the estimate.

    Raises:
        InfeasibleStartError: the start is at the Möbius map's pole (no heading window).
    """
    setup = robust_setup(scenario)
    law = make_law(scenario, setup)
    g = law.geometry
    x, y, heading = start_pose(scenario)
    state = law.transformed_state(x, y, heading)
    error0 = float(abs(state.error))
    feasible = error0 < law.barrier_delta
    window = heading_window(law, x, y)
    paper_window = heading_window(law, x, y, law.delta_T)
    barrier_gain = setup.kappa / (law.barrier_delta * law.barrier_delta)
    robot = scenario.robot
    omega_wheel_max = turn_rate_range_radps(
        robot.speed, robot.dimensions.wheel_speed_limit_mps, robot.dimensions.wheel_separation_m
    )
    estimate = estimate_run(scenario, video=False)
    report: dict[str, Any] = {
        "scenario": scenario.name,
        "backend": scenario.backend,
        "lam": g.lam,
        "mu": g.mu,
        "alpha_s": g.roots.alpha_s,
        "alpha_l": g.roots.alpha_l,
        "root": g.root,
        "alpha": g.alpha,
        "sigma": law.sigma,
        "sign_delta": g.sign_delta,
        "direction": scenario.geometry.orbit.direction,
        "orbit_image_radius": g.orbit_image_radius,
        "fence_image_radius": g.fence_image_radius,
        "delta_T": law.delta_T,
        "fence_margin_m": scenario.controller.fence_margin,
        "rho0": [float(state.rho.real), float(state.rho.imag)],
        "gamma0_deg": math.degrees(math.atan2(state.heading_unit.imag, state.heading_unit.real)),
        "E0": error0,
        "feasible": feasible,
        "paper_feasible": error0 < law.delta_T,
        "heading_deg": scenario.robot.start.heading_deg,
        "heading_window_deg": window.intervals_deg(),
        "heading_window_width_deg": math.degrees(window.width_rad),
        "paper_heading_window_deg": paper_window.intervals_deg(),
        "paper_heading_window_width_deg": math.degrees(paper_window.width_rad),
        "best_heading_deg": math.degrees(window.best_heading_rad),
        "robust": setup.to_dict(),
        "robot": robot.resolved(),
        "prealign": scenario.robot.prealign,
        "omega_bound": None,
        "omega_bound_tight": None,
        "omega_wheel_max_radps": omega_wheel_max,
        "omega_bound_fits_wheels": None,
        "E_bound": None,
        "position_bound": None,
        "steady_state_omega_radps": robot.speed / scenario.geometry.orbit.radius,
        "kappa": setup.kappa,
        "kappa_given": scenario.controller.kappa,
        "barrier_gain_per_s": barrier_gain,
        "kappa_exceeds_plant": barrier_gain > setup.plant_gain_limit_per_s,
        "gain_cap_binds_at_orbit": barrier_gain >= setup.max_gain_per_s,
        "barrier_time_constant_s": barrier_time_constant(law.barrier_delta, setup.kappa, law.max_gain),
        "kappa_note": KAPPA_NOTE,
        "estimate_time_s": estimate.time_s,
        "estimate_memory_bytes": int(estimate.memory_bytes),
        "robot_warnings": tuple(robot_warnings(scenario)),
        "local_margin_warnings": tuple(local_margin_warnings(scenario, setup)),
    }
    if feasible:
        b = thm6_bounds(law, x, y, heading)
        report.update(
            omega_bound=b.omega_max_radps,
            omega_bound_tight=b.omega_max_tight_radps,
            omega_bound_fits_wheels=b.omega_max_radps <= omega_wheel_max,
            E_bound=b.error_abs_max,
            position_bound={"center": list(b.position_center_xy_m), "radius": b.position_radius_m},
        )
    if scenario.controller.law == "cbf":
        report["cbf"] = cbf_a_priori(scenario, omega_wheel_max)
    return CheckResult(**report)


def cbf_a_priori(scenario: Scenario, omega_wheel_max_radps: float) -> dict[str, Any]:
    """``check``'s figures of the CBF law: the start under the barrier, the heading window, the
    turn-rate bound it may ask for against the wheels, ``guaranteed`` and the h margin."""
    setup = cbf_setup(scenario)
    law = make_cbf_law(scenario, setup)
    x, y, heading = start_pose(scenario)
    h0, _ = law.barrier(x, y, heading)
    window = cbf_heading_window(law, x, y)
    bound = turn_rate_bound_radps(law)
    return {
        "feasible_start": bool(is_feasible_start(law, x, y, heading)),
        "h0_m2": float(h0),
        "heading_window_deg": [[math.degrees(lo), math.degrees(hi)] for lo, hi in window.intervals_rad],
        "heading_window_width_deg": math.degrees(window.width_rad),
        "best_heading_deg": math.degrees(window.best_heading_rad),
        "turn_rate_bound_radps": bound,
        "omega_wheel_max_radps": omega_wheel_max_radps,
        "bound_fits_wheels": bound <= omega_wheel_max_radps,
        "escape_turn_rate_radps": law.speed_mps / law.turn_radius_m,
        "sampled_floor_m2": setup.margin.sampled_floor if setup.margin is not None else None,
        **setup.to_dict(),
    }


def cbf_lines(cbf: dict[str, Any]) -> list[str]:
    """``check``'s lines on the CBF law (:func:`cbf_a_priori`)."""
    parts = [name for name in ROBUST_PARTS if cbf[name]]
    window = ", ".join(f"[{lo:.2f}, {hi:.2f}]" for lo, hi in cbf["heading_window_deg"]) or "none"
    verdict = "feasible (>=" if cbf["feasible_start"] else "INFEASIBLE (<"
    fits = "fits" if cbf["bound_fits_wheels"] else "does NOT fit"
    guaranteed = (
        "yes: omega_max >= v / rho, the constraint is feasible on the whole safe set"
        if cbf["guaranteed"]
        else "NO: omega_max < v / rho, the constraint can conflict with the wheels' bound"
    )
    lines = [
        "law                CBF-QP (turning-circle barrier, vector-field nominal; docs/cbf.md)",
        f"cbf robust parts   {'on: ' + (', '.join(parts) or 'no part') if cbf['enabled'] else 'off'}",
        f"cbf gains          gamma = {cbf['barrier_gain_per_s']:.4g} 1/s, k_theta = "
        f"{cbf['heading_gain_per_s']:.4g} 1/s (cap {cbf['max_gain_per_s']:.3g} 1/s), rho = "
        f"{cbf['turn_radius_m']:.4g} m",
    ]
    margin = cbf["margin"]
    if margin is not None:
        lines.append(
            f"cbf h margin       {cbf['h_margin_m2']:.4g} m^2 = hold {margin['hold']:.3g} (worst case, "
            f"commands up to {1000.0 * margin['command_age_s']:.3g} ms old) + noise "
            f"{margin['noise']:.3g} (statistical, 3 sigma); the orbit leaves {margin['room']:.4g} m^2"
        )
    else:
        lines.append("cbf h margin       0 (sampled_margin off)")
    lines += [
        f"cbf start          h_c(0) = {cbf['h0_m2']:.4g} m^2 -> {verdict} h_margin = "
        f"{cbf['h_margin_m2']:.4g})",
        f"cbf window         {window} deg (width {cbf['heading_window_width_deg']:.2f}, best "
        f"{cbf['best_heading_deg']:.2f})",
        f"cbf |omega| bound  {cbf['turn_rate_bound_radps']:.4g} rad/s; {fits} the wheels (max "
        f"{cbf['omega_wheel_max_radps']:.4g} rad/s at this speed); escape turn v / rho = "
        f"{cbf['escape_turn_rate_radps']:.4g} rad/s",
        f"cbf guaranteed     {guaranteed}",
    ]
    return lines


MARGIN_PART_NAMES = {
    "hold": "hold",
    "noise_position": "position noise",
    "noise_heading": "heading noise",
    "latency": "latency",
}
"""The margin's parts as ``check`` names them (keys of ``MarginTerms.shares``)."""


def margin_lines(robust: dict[str, Any]) -> list[str]:
    """``check``'s lines on the sampled-data margin: each part with its share and the key that
    changes it, what the bound assumed, and the one-hold argument's condition."""
    m = robust["margin"]
    lines = [
        f"sampled margin     delta' = {robust['delta_robust']:.6g} = delta_T - {m['total']:.3g} "
        f"({100.0 * robust['delta_robust'] / robust['delta_T']:.1f} % of delta_T kept)"
    ]
    for part, share in m["shares"].items():
        keys = " / ".join(MARGIN_KEYS[part])
        kind = f"statistical, {NOISE_SIGMAS:g} sigma" if part.startswith("noise") else "worst case"
        lines.append(f"  {MARGIN_PART_NAMES[part]:<16} {m[part]:.3g} ({100.0 * share:.0f} %, {kind}; {keys})")
    lines.append(
        f"  from             |omega| <= {m['turn_rate_max_radps']:.4g} rad/s, |d/dt feed-forward| <= "
        f"{m['feedforward_rate_radps2']:.4g} rad/s^2, g <= {m['gain_per_s']:.4g} 1/s, commands up to "
        f"{1000.0 * m['command_age_s']:.3g} ms old, |dE/dr| <= {m['lipschitz']:.3g} /m"
    )
    fits = m["fits_wheels"]
    lines.append(
        f"  condition        the law's |omega| <= {m['law_turn_rate_max_radps']:.4g} rad/s "
        f"{'fits' if fits else 'exceeds'} the wheels' {m['wheel_turn_rate_max_radps']:.4g} rad/s: "
        + ("holds" if fits else "FAILS: a saturated command is outside the margin's argument")
    )
    holds = m["condition_holds"]
    verdict = "holds" if holds else "FAILS: the hold term is not a bound here (turn the gain cap on)"
    lines.append(
        f"  condition        g H = {m['gain_horizon']:.3g} {'<=' if holds else '>'} {MAX_GAIN_HORIZON:g} "
        f"(one sampled correction does not overshoot): {verdict}"
    )
    return lines + local_margin_lines(robust)


def local_margin_lines(robust: dict[str, Any]) -> list[str]:
    """``check``'s lines on the local margin (``controller.robust.local_margin``), if it applies."""
    region = robust.get("local_region")
    if region is None:
        return []
    share = region["pole_distance_max"] / region["pole_distance_whole"]
    return [
        f"  local margin     over the start's nominal path: |rho - 1| <= {region['pole_distance_max']:.4g} "
        f"({100.0 * share:.0f} % of the whole region's {region['pole_distance_whole']:.4g}); the global "
        f"margin {robust['margin_global_total']:.3g} refuses this start",
        f"  local region     |E| + margin <= {region['level_error_abs']:.4g} (the global delta') after "
        f"{region['band_time_s']:.3g} s; the region holds the path's first {region['region_time_s']:.3g} s "
        f"({region['path_length_m']:.3g} m), widened by {region['tube_m']:g} m (measured allowances, "
        "not bounds)",
    ]


def format_report(result: CheckResult) -> str:
    """Human-readable lines of :func:`a_priori`."""
    report = result.to_dict()
    if report.get("cbf") is not None:
        return _format_cbf_report(result)
    window = ", ".join(f"[{lo:.2f}, {hi:.2f}]" for lo, hi in report["heading_window_deg"]) or "none"
    lines = [
        f"scenario           {report['scenario']} ({report['backend']} backend)",
        f"standard form      lambda = {report['lambda']:.6g}, mu = {report['mu']:.6g}",
        f"roots              alpha_s = {report['alpha_s']:.6g}, alpha_l = {report['alpha_l']:.6g}",
        f"chosen             {report['root']} root: alpha = {report['alpha']:.6g}, "
        f"sigma = {report['sigma']:.6g} ({report['direction']})",
        f"images             |w| = {report['orbit_image_radius']:.6g} (orbit), "
        f"{report['fence_image_radius']:.6g} (fence)",
        f"delta_T            {report['delta_T']:.6g}",
    ]
    r = report["robot"]
    lines.append(
        f"robot              {r['preset']}: wheel radius {r['wheel_radius_m']:g} m, separation "
        f"{r['wheel_separation_m']:g} m, body radius {r['body_radius_m']:g} m, wheel limit "
        f"{r['wheel_speed_limit_mps']:g} m/s"
    )
    robust = report["robust"]
    if robust["enabled"]:
        parts = [name for name in ROBUST_PARTS if robust[name]]
        lines.append(f"robust layer       on: {', '.join(parts) or 'no part'}")
        if robust["margin"] is not None:
            lines += margin_lines(robust)
        lines.append(
            f"gain cap           {robust['max_gain_per_s']:.3g} 1/s (plant follows "
            f"{robust['plant_gain_limit_per_s']:.3g} 1/s)"
        )
        if report["gain_cap_binds_at_orbit"]:
            lines.append(
                f"note               the gain cap binds at the orbit (kappa / delta'^2 = "
                f"{report['barrier_gain_per_s']:.3g} 1/s >= {robust['max_gain_per_s']:.3g}): a larger "
                "kappa no longer changes the run"
            )
        paper = ", ".join(f"[{lo:.2f}, {hi:.2f}]" for lo, hi in report["paper_heading_window_deg"]) or "none"
        lines.append(f"paper window       {paper} deg (|E| < delta_T)")
    else:
        lines.append("robust layer       off: the paper's law as printed")
    delta_name = "delta'" if robust["margin"] is not None else "delta_T"
    delta = robust["delta_robust"] if robust["margin"] is not None else report["delta_T"]
    verdict = "feasible (<" if report["feasible"] else "INFEASIBLE (>="
    lines += [
        f"|E(0)|             {report['E0']:.6g} -> {verdict} {delta_name} = {delta:.6g})",
        f"heading window     {window} deg (width {report['heading_window_width_deg']:.2f}, "
        f"best {report['best_heading_deg']:.2f}, start {report['heading_deg']:g})",
    ]
    if report["feasible"]:
        fits = "fits" if report["omega_bound_fits_wheels"] else "does NOT fit"
        lines.append(
            f"thm6 |omega| bound {report['omega_bound']:.6g} rad/s "
            f"(tight {report['omega_bound_tight']:.6g}); "
            f"{fits} the wheels (max {report['omega_wheel_max_radps']:.6g} rad/s at this speed)"
        )
    elif report["prealign"]:
        lines.append("pre-alignment      on: the robot will first turn in place to the best heading")
    given = report["kappa_given"]
    shown = f"auto = {report['kappa']:.4g}" if robust["kappa_auto"] else f"{given:g}"
    if not robust["kappa_auto"] and report["kappa"] != given:
        shown += f" ({report['kappa']:.4g} with delta')"
    lines.append(
        f"kappa              {shown}: barrier gain kappa / delta^2 = "
        f"{report['barrier_gain_per_s']:.3g} 1/s, decay time of |E| near the orbit "
        f"{report['barrier_time_constant_s']:.3g} s"
    )
    if report["kappa_exceeds_plant"]:
        lines.append(
            f"WARNING            kappa asks for a heading gain of {report['barrier_gain_per_s']:.3g} 1/s; "
            f"this plant follows {robust['plant_gain_limit_per_s']:.3g} 1/s"
            + (" (the gain cap holds it there)" if robust["gain_cap"] else "; expect chatter or a breach")
        )
    lines += [f"WARNING            {warning}" for warning in report["robot_warnings"]]
    lines += [f"note               {warning}" for warning in report["local_margin_warnings"]]
    lines.append(f"note               {report['kappa_note']}")
    need = describe_need(result.estimate_time_s, result.estimate_memory_bytes)
    lines.append(f"run estimate       {need} (without video)")
    return "\n".join(lines)


def _format_cbf_report(result: CheckResult) -> str:
    """Human-readable lines of :func:`a_priori` for the CBF law: the geometry and the Möbius
    figures that are logged and judged for it too (delta_T, |E(0)|), then :func:`cbf_lines`."""
    report = result.to_dict()
    r = report["robot"]
    lines = [
        f"scenario           {report['scenario']} ({report['backend']} backend)",
        f"chosen             {report['root']} root: alpha = {report['alpha']:.6g}, "
        f"sigma = {report['sigma']:.6g} ({report['direction']})",
        f"delta_T            {report['delta_T']:.6g} (|E| is logged and judged for the CBF law too)",
        f"|E(0)|             {report['E0']:.6g}",
        f"robot              {r['preset']}: wheel radius {r['wheel_radius_m']:g} m, separation "
        f"{r['wheel_separation_m']:g} m, body radius {r['body_radius_m']:g} m, wheel limit "
        f"{r['wheel_speed_limit_mps']:g} m/s",
        *cbf_lines(report["cbf"]),
    ]
    lines += [f"WARNING            {warning}" for warning in report["robot_warnings"]]
    need = describe_need(result.estimate_time_s, result.estimate_memory_bytes)
    lines.append(f"run estimate       {need} (without video)")
    return "\n".join(lines)
