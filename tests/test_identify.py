"""``geofence-mujoco identify``: the shipped plant facts are its results, and a facts file named
by ``robot.plant_facts`` is what the robust layer then uses.

Tolerances, against the constants of ``robots/plant_facts.py`` (rounded there): wheel
acceleration within 0.005 m/s^2 (2 decimals), slip time within 0.05 ms (0.1 ms), turn lag
and heading-gain limit exact (whole control periods, a grid value).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from geofence_mujoco.cli.app import main
from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.errors import ConfigError, OutputError
from geofence_mujoco.loop.assembly import scenario_plant_facts
from geofence_mujoco.physics.identify import gain_scan, identify
from geofence_mujoco.robots.plant_facts import (
    DIMENSION_FIELDS,
    KHEPERA_MAX_HEADING_GAIN_PER_S,
    PHYSICS_DRIVES,
    DriveFacts,
    FactsFile,
    plant_facts,
    read_facts_file,
    write_facts_file,
)
from geofence_mujoco.robots.presets import PRESET_NAMES
from geofence_mujoco.runs.check_report import robot_warnings

REPO = Path(__file__).resolve().parents[1]
EXPERIMENT = REPO / "scenarios" / "khepera_experiment.yaml"
ACCEL_TOL_MPS2 = 0.005
SLIP_TOL_S = 0.5e-4


def _preset(preset: str, *overrides: str):
    return load_scenario(
        EXPERIMENT,
        [
            "video.enabled=false",
            f"robot.preset={preset}",
            "robot.wheel_speed_limit=null",
            "robot.speed=0.05",
            *overrides,
        ],
    )


def _facts_file(tmp_path: Path, drive: DriveFacts, scenario) -> Path:
    dims = scenario.robot.dimensions
    facts = FactsFile(drive, scenario.robot.preset, {f: getattr(dims, f) for f in DIMENSION_FIELDS}, {}, {})
    return write_facts_file(tmp_path / "facts.json", facts)


@pytest.mark.parametrize("preset", PRESET_NAMES)
def test_the_open_loop_identification_reproduces_the_shipped_drive(preset):
    drive = identify(_preset(preset), scan=False).facts.drive
    shipped = PHYSICS_DRIVES[preset]
    assert abs(drive.wheel_accel_mps2 - shipped.wheel_accel_mps2) <= ACCEL_TOL_MPS2
    assert abs(drive.slip_time_s - shipped.slip_time_s) <= SLIP_TOL_S
    assert math.isclose(drive.turn_lag_s, shipped.turn_lag_s)
    assert drive.max_heading_gain_per_s == KHEPERA_MAX_HEADING_GAIN_PER_S


def test_the_epuck_gain_scan_is_undecided_and_keeps_the_kheperas_limit():
    """At the e-puck's scaled speed the law itself has not converged after the scan's run (the
    ideal unicycle's residual is above 1 cm): the shipped e-puck value is the Khepera's."""
    scenario = _preset("epuck")
    result = gain_scan(scenario, PHYSICS_DRIVES["epuck"])
    assert not result.decided
    assert {r.verdict for r in result.runs} == {"undecided"}
    assert result.max_heading_gain_per_s == PHYSICS_DRIVES["epuck"].max_heading_gain_per_s


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["khepera4", "turtlebot3_burger"])
def test_the_gain_scan_reproduces_the_shipped_heading_gain_limit(preset):
    """Khepera: calm at 1 and 1.5 1/s, chatter at 2 1/s at 0.7 m/s -> 1.5 1/s (about 16 s).
    TurtleBot3: undecided at its slower scaled speed -> the Khepera's (about 4 s)."""
    result = gain_scan(_preset(preset), PHYSICS_DRIVES[preset])
    assert result.max_heading_gain_per_s == PHYSICS_DRIVES[preset].max_heading_gain_per_s
    assert result.decided == (preset == "khepera4")
    if preset == "khepera4":
        assert result.runs[-1].verdict == "chatter" and result.runs[-1].max_gain_per_s == 2.0
        assert all(r.verdict == "calm" for r in result.runs[:-2])


def test_a_facts_file_round_trips_and_is_never_written_over_a_users_file(tmp_path):
    scenario = _preset("khepera4")
    drive = DriveFacts(2.5, 0.03, 1.0, -0.008)
    path = _facts_file(tmp_path, drive, scenario)
    back = read_facts_file(path)
    assert back.drive == drive and back.preset == "khepera4"
    assert back.dimensions["wheel_separation_m"] == scenario.robot.dimensions.wheel_separation_m
    write_facts_file(path, back)  # its own file: replaced
    mine = tmp_path / "mine.json"
    mine.write_text("{}\n", encoding="utf-8")
    with pytest.raises(OutputError, match="did not write"):
        write_facts_file(mine, back)
    assert mine.read_text(encoding="utf-8") == "{}\n"


def test_robot_plant_facts_changes_the_plant_facts_and_resolves_against_the_scenario_folder(tmp_path):
    base = _preset("khepera4")
    drive = DriveFacts(2.0, 0.03, 0.8, -0.007)
    _facts_file(tmp_path, drive, base)
    data = json.loads(json.dumps(base.to_dict()))
    data["robot"]["plant_facts"] = "facts.json"
    source = tmp_path / "scenario.yaml"
    source.write_text(json.dumps(data), encoding="utf-8")  # JSON is YAML
    scenario = load_scenario(source)
    assert scenario.robot.plant_facts == str(tmp_path / "facts.json")
    assert scenario_plant_facts(scenario) == plant_facts("physics", 0.1054, drive=drive)
    assert scenario_plant_facts(scenario) != scenario_plant_facts(base)
    assert scenario_plant_facts(scenario).max_heading_gain_per_s == 0.8


@pytest.mark.parametrize(
    ("content", "reason"),
    [(None, "file not found"), ("not json", "not valid JSON"), ('{"tool": "x"}', "not a plant facts file")],
)
def test_a_missing_or_invalid_facts_file_is_a_config_error_naming_the_key(tmp_path, content, reason):
    path = tmp_path / "facts.json"
    if content is not None:
        path.write_text(content, encoding="utf-8")
    with pytest.raises(ConfigError, match=reason) as info:
        _preset("khepera4", f"robot.plant_facts={path}")
    assert info.value.field == "robot.plant_facts"


def test_check_warns_when_explicit_dimensions_run_on_the_presets_facts(tmp_path):
    def facts_warnings(scenario):
        return [w for w in robot_warnings(scenario) if "plant" in w]

    assert facts_warnings(_preset("khepera4")) == []
    assert facts_warnings(_preset("khepera4", "robot.wheel_speed_limit=0.814")) == []
    heavy = _preset("khepera4", "robot.mass=0.8", "robot.wheel_radius=0.025")
    (warning,) = facts_warnings(heavy)
    assert "robot.wheel_radius, robot.mass" in warning and "geofence-mujoco identify SCENARIO.yaml" in warning
    assert facts_warnings(_preset("khepera4", "robot.mass=0.8", "backend=kinematic")) == []
    path = _facts_file(tmp_path, PHYSICS_DRIVES["khepera4"], heavy)
    assert (
        facts_warnings(
            _preset("khepera4", "robot.mass=0.8", "robot.wheel_radius=0.025", f"robot.plant_facts={path}")
        )
        == []
    )
    (stale,) = facts_warnings(_preset("khepera4", f"robot.plant_facts={path}"))
    assert "measured on a khepera4 whose robot.wheel_radius, robot.mass differ" in stale


def test_identify_on_a_bad_path_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["identify", str(tmp_path / "missing.yaml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "missing.yaml" in err[0] and "Traceback" not in err[0]
    mine = tmp_path / "mine.json"
    mine.write_text("keep\n", encoding="utf-8")
    assert main(["identify", str(EXPERIMENT), "--facts", str(mine), "--no-gain-scan"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--facts" in err[0] and mine.read_text(encoding="utf-8") == "keep\n"


def test_identify_writes_a_facts_file_the_scenario_can_name(tmp_path, capsys):
    out = tmp_path / "kh.plant_facts.json"
    assert main(["identify", str(EXPERIMENT), "--facts", str(out), "--no-gain-scan", "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "robust layer uses" in printed and str(out) in printed
    facts = read_facts_file(out)
    assert facts.drive.turn_lag_s == PHYSICS_DRIVES["khepera4"].turn_lag_s
    assert "versions" in json.loads(out.read_text(encoding="utf-8"))
    scenario = load_scenario(EXPERIMENT, [f"robot.plant_facts={out}"])
    assert scenario_plant_facts(scenario).lag_s == PHYSICS_DRIVES["khepera4"].turn_lag_s
