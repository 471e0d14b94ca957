"""The front door's contract, the same for all six commands: help text, failures, exit codes."""

from __future__ import annotations

import argparse
import importlib
import json
import re

import numpy as np
import pytest
import yaml

from conftest import SCENARIOS, scenario_dict
from geofence_mujoco.cli import map as map_cli
from geofence_mujoco.cli.app import main, parser
from geofence_mujoco.config.loading import parse_scenario
from geofence_mujoco.core.feasibility import heading_window
from geofence_mujoco.errors import Judged, judged_exit_code
from geofence_mujoco.sweep import containment_map
from test_sweep import SMALL_SWEEP, write_sweep

COMMANDS = ("check", "run", "compare", "view", "sweep", "map", "identify")
LOADER = {"sweep": "load_sweep"}
"""The name each command module loads its input with (default ``load_scenario``)."""
WEAK_BARRIER = scenario_dict(duration=2.0, controller={"rate_hz": 100, "kappa": 0.0005})
"""Some runs of its map, from headings outside the window, leave the fence (test_map)."""


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    top = parser()
    (sub,) = [a for a in top._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(sub.choices)


@pytest.fixture
def inputs(tmp_path):
    """The input file of each command: the paper scenario, or a small sweep of it."""
    scenario = tmp_path / "s.yaml"
    scenario.write_text(yaml.safe_dump(scenario_dict(duration=1.0)), encoding="utf-8")
    sweep = write_sweep(tmp_path, {**SMALL_SWEEP, "samples": 1, "grid": {}, "groups": []})
    return {command: str(sweep if command == "sweep" else scenario) for command in COMMANDS}


def _stderr_lines(capsys) -> list[str]:
    return capsys.readouterr().err.strip().splitlines()


# --- help --------------------------------------------------------------------------------------


def test_the_top_level_help_lists_every_command_with_a_description(capsys):
    assert main(["--help"]) == 0
    lines = capsys.readouterr().out.splitlines()
    for command in COMMANDS:
        described = [line.split(None, 1) for line in lines if line.strip().startswith(command + " ")]
        assert described and len(described[0]) == 2 and described[0][1].strip(), command
    assert set(_subparsers()) == set(COMMANDS)


@pytest.mark.parametrize("command", COMMANDS)
def test_every_option_of_every_command_has_help_text(command, capsys):
    parser = _subparsers()[command]
    assert parser.description, command
    for action in parser._actions:
        assert action.help and action.help != argparse.SUPPRESS, (command, action.option_strings)
    assert main([command, "--help"]) == 0
    shown = capsys.readouterr().out
    for action in parser._actions:
        for flag in action.option_strings:
            assert flag in shown, (command, flag)


def test_the_shared_flags_have_one_help_text():
    # the same words in every command; only the parenthesis and the example differ
    helps: dict[str, set[str]] = {}
    for command in _subparsers().values():
        for action in command._actions:
            for flag in action.option_strings:
                helps.setdefault(flag, set()).add(re.split(r" \(|, e\.g\. ", action.help)[0])
    for flag in ("--set", "--debug", "--out", "--workers", "--scheduler", "--progress", "--no-progress"):
        assert len(helps[flag]) == 1, (flag, helps[flag])


# --- one wrapper for failures and interrupts -----------------------------------------------------


@pytest.mark.parametrize("command", COMMANDS)
def test_a_missing_input_is_one_line_and_exit_2(command, tmp_path, capsys):
    assert main([command, str(tmp_path / "missing.yaml")]) == 2
    (line,) = _stderr_lines(capsys)
    assert line.startswith("error: ") and "missing.yaml" in line


@pytest.mark.parametrize("command", COMMANDS)
def test_an_unknown_flag_is_one_line_and_exit_2(command, inputs, capsys):
    assert main([command, inputs[command], "--no-such-flag"]) == 2
    (line,) = _stderr_lines(capsys)
    assert f"geofence-mujoco {command}:" in line and "--no-such-flag" in line


@pytest.mark.parametrize("command", ["run", "compare", "sweep", "map"])
def test_progress_and_no_progress_together_are_refused(command, inputs, capsys):
    assert main([command, inputs[command], "--progress", "--no-progress"]) == 2
    (line,) = _stderr_lines(capsys)
    assert "not allowed with argument" in line


def _broken_loader(monkeypatch, command, exception):
    def load(*_args, **_kwargs):
        raise exception

    module = importlib.import_module(f"geofence_mujoco.cli.{command}")
    monkeypatch.setattr(module, LOADER.get(command, "load_scenario"), load)


@pytest.mark.parametrize("command", COMMANDS)
def test_an_unexpected_error_is_exit_3_with_the_bug_line(command, inputs, monkeypatch, capsys):
    _broken_loader(monkeypatch, command, ZeroDivisionError("boom"))
    assert main([command, inputs[command]]) == 3
    (line,) = _stderr_lines(capsys)
    assert "unexpected ZeroDivisionError: boom" in line and "this is a bug" in line


@pytest.mark.parametrize("command", COMMANDS)
def test_debug_prints_the_traceback_first(command, inputs, monkeypatch, capsys):
    _broken_loader(monkeypatch, command, ZeroDivisionError("boom"))
    assert main([command, inputs[command], "--debug"]) == 3
    err = capsys.readouterr().err
    assert err.startswith("Traceback") and err.strip().splitlines()[-1].startswith("error: unexpected")


@pytest.mark.parametrize("command", COMMANDS)
def test_an_interrupt_is_one_line_and_exit_130(command, inputs, monkeypatch, capsys):
    _broken_loader(monkeypatch, command, KeyboardInterrupt())
    assert main([command, inputs[command]]) == 130
    (line,) = _stderr_lines(capsys)
    assert line.startswith("interrupted")


# --- one exit-code decision ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("judged", "code"),
    [
        (Judged(0), 0),
        (Judged(5), 0),
        (Judged(5, n_breached=1), 1),
        (Judged(5, 1, 1), 3),
        (Judged(5, 0, 2), 3),
    ],
)
def test_the_exit_code_is_decided_by_what_was_judged(judged, code):
    assert judged_exit_code(judged) == code


@pytest.mark.slow
def test_compare_exits_1_when_the_second_variant_leaves_the_fence(tmp_path, capsys):
    # the Möbius law stays inside, the baseline swings out (scenarios/compare_baseline.yaml)
    args = [
        "compare",
        SCENARIOS / "compare_baseline.yaml",
        "--set",
        "backend=kinematic",
        "--set",
        "duration=3",
    ]
    code = main([*map(str, args), "--no-video", "--no-progress", "--out", str(tmp_path / "c")])
    variants = json.loads((tmp_path / "c" / "compare.json").read_text())["variants"]
    assert [v["contained"] for v in variants.values()] == [True, False]
    assert code == 1
    assert "LEFT THE FENCE" in capsys.readouterr().out


def _weak_plan():
    return containment_map.plan_map(parse_scenario(WEAK_BARRIER), 13, 4, 1)


def test_the_map_judges_the_runs_from_feasible_start_poses():
    plan = _weak_plan()
    _, p, _, _ = containment_map.chunk_inputs(plan, 0, plan.n_runs)
    law = plan.shared.law
    expected = [
        heading_window(law, float(x), float(y)).contains(float(h))
        for x, y, h in zip(p.start.x_m, p.start.y_m, p.start.heading_rad, strict=True)
    ]
    feasible = map_cli.feasible_runs(plan)
    assert feasible.ravel().tolist() == expected
    assert 0 < feasible.sum() < feasible.size
    contained = np.ones_like(feasible)
    assert map_cli.judge(plan, contained) == Judged(int(feasible.sum()))
    assert judged_exit_code(map_cli.judge(plan, feasible.copy())) == 0  # every infeasible run breached
    breached_once = contained.copy()
    breached_once[np.argwhere(feasible)[0][0], np.argwhere(feasible)[0][1]] = False
    assert map_cli.judge(plan, breached_once) == Judged(int(feasible.sum()), n_breached=1)


@pytest.fixture
def weak_scenario(tmp_path):
    path = tmp_path / "weak.yaml"
    path.write_text(yaml.safe_dump(WEAK_BARRIER), encoding="utf-8")
    return ["map", str(path), "--resolution", "13", "--headings", "4", "--no-progress"]


def test_a_map_whose_only_breaches_start_outside_the_window_exits_0(weak_scenario, tmp_path, capsys):
    assert main([*weak_scenario, "--out", str(tmp_path / "m")]) == 0
    report = json.loads((tmp_path / "m" / "map.json").read_text())
    assert report["runs_contained"] < report["runs"]
    n_judged = int(map_cli.feasible_runs(_weak_plan()).sum())
    assert f"0/{n_judged} runs from feasible starts left the fence" in capsys.readouterr().out


@pytest.mark.slow
def test_a_map_exits_1_when_a_run_from_a_feasible_start_leaves_the_fence(
    weak_scenario, tmp_path, monkeypatch, capsys
):
    real = containment_map.run_map

    def one_feasible_breach(plan, **kwargs):
        maps = real(plan, **kwargs)
        pos, column = np.argwhere(map_cli.feasible_runs(plan))[0]
        maps["contained_runs"][pos, column] = False
        return maps

    monkeypatch.setattr(map_cli, "run_map", one_feasible_breach)
    assert main([*weak_scenario, "--out", str(tmp_path / "m")]) == 1
    n_judged = int(map_cli.feasible_runs(_weak_plan()).sum())
    assert f"1/{n_judged} runs from feasible starts left the fence" in capsys.readouterr().out
