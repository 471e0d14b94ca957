"""The barrier-free baseline law and the shipped comparison with the Möbius law."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import SCENARIOS, scenario_dict
from geofence_mujoco.config.loading import load_scenario, parse_scenario
from geofence_mujoco.core.baseline import BaselineLaw
from geofence_mujoco.core.geometry import Circle
from geofence_mujoco.errors import ConfigError, ModelError
from geofence_mujoco.runs.runner import run_scenario


def test_on_the_orbit_it_turns_at_v_over_r_in_both_directions():
    orbit = Circle((1.0, -2.0), 0.8)
    phase = np.linspace(0, 2 * np.pi, 9)
    z = orbit.center + 0.8 * np.exp(1j * phase)
    ccw = BaselineLaw(orbit, 0.4, 1.0, "ccw").omega(z.real, z.imag, phase + np.pi / 2)
    cw = BaselineLaw(orbit, 0.4, 1.0, "cw").omega(z.real, z.imag, phase - np.pi / 2)
    np.testing.assert_allclose(ccw.omega_radps, 0.5)
    np.testing.assert_allclose(cw.omega_radps, -0.5)
    np.testing.assert_allclose(ccw.error_abs, 0.0, atol=1e-12)


def test_clockwise_is_the_mirror_image():
    orbit = Circle((0.0, 0.0), 1.0)
    rng = np.random.default_rng(0)
    x, y, h = rng.uniform(-2, 2, 50), rng.uniform(-2, 2, 50), rng.uniform(-np.pi, np.pi, 50)
    a = BaselineLaw(orbit, 0.5, 2.0, "ccw").omega(x, y, h)
    b = BaselineLaw(orbit, 0.5, 2.0, "cw").omega(x, -y, -h)
    np.testing.assert_allclose(b.omega_radps, -a.omega_radps)


@pytest.mark.slow
@pytest.mark.parametrize("heading_deg", [-30.0, 120.0, 179.0])
def test_lyapunov_function_never_increases_and_it_converges_from_any_heading(heading_deg, tmp_path):
    """V = |e|^2 / 2 is non-increasing even where the Möbius law has no feasible start."""
    data = scenario_dict(
        duration=40.0,
        robot={"start": {"heading_deg": heading_deg}, "speed": 0.5},
        controller={"law": "baseline", "baseline_gain": 1.0, "rate_hz": 1000},
    )
    outcome = run_scenario(parse_scenario(data), tmp_path / "run", write_plots=False)
    log = np.genfromtxt(tmp_path / "run" / "log.csv", delimiter=",", names=True)
    assert np.max(np.diff(log["e_abs"])) < 1e-6
    assert outcome.summary.final_orbit_error_m < 0.01


def test_baseline_gain_is_validated():
    with pytest.raises(ModelError, match="gain_per_m"):
        BaselineLaw(Circle((0, 0), 1), 0.5, 0.0)
    with pytest.raises(ConfigError, match="controller.baseline_gain"):
        parse_scenario(scenario_dict(controller={"law": "baseline", "baseline_gain": -1}))


@pytest.mark.slow
def test_shipped_comparison_baseline_leaves_the_fence_and_mobius_does_not():
    path = SCENARIOS / "compare_baseline.yaml"
    mobius = run_scenario(load_scenario(path), None).summary
    baseline = run_scenario(load_scenario(path, ["controller.law=baseline"]), None).summary
    assert mobius.contained and mobius.max_E_over_delta_T < 1.0
    assert not baseline.contained
    assert baseline.min_fence_margin_m < -0.05
    assert baseline.final_orbit_error_m < 0.02, "the baseline still converges: it leaves the fence on the way"


@pytest.mark.slow
def test_compare_writes_both_run_folders_and_a_side_by_side_video(tmp_path, capsys):
    import json

    import av

    from geofence_mujoco.cli.app import main

    out = tmp_path / "cmp"
    args = [
        "compare", str(SCENARIOS / "compare_baseline.yaml"), "--out", str(out),
        "--video", str(tmp_path / "c.mp4"), "--no-progress",
        "--set", "duration=2", "--set", "video.width=320", "--set", "video.height=240",
    ]  # fmt: skip
    assert main(args) == 1  # the baseline leaves the fence; compare judges both variants
    report = json.loads((out / "compare.json").read_text())
    assert set(report["variants"]) == {"mobius_small", "baseline"}
    for label in report["variants"]:
        assert (out / label / "summary.json").is_file() and (out / label / "log.csv").is_file()
    baseline_summary = json.loads((out / "baseline" / "summary.json").read_text())
    assert baseline_summary["scenario"] == "compare_baseline"
    with av.open(str(tmp_path / "c.mp4")) as container:
        stream = container.streams.video[0]
        assert (stream.codec_context.name, stream.width, stream.height) == ("h264", 320, 240)
        assert sum(1 for _ in container.decode(stream)) == 60
    assert "baseline" in capsys.readouterr().out
