"""Issue 9: output safety, one exit-code contract, strict parsing, numeric and resource limits."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest
import yaml

from conftest import SCENARIOS, scenario_dict
from geofence_mujoco.cli import sweep as command
from geofence_mujoco.cli.app import main
from geofence_mujoco.config import yamlio
from geofence_mujoco.config.loading import parse_scenario
from geofence_mujoco.core.geometry import Circle, GeofenceGeometry
from geofence_mujoco.errors import ConfigError, GeometryError, shorten
from geofence_mujoco.runs.output import (
    MARKER_NAME,
    atomic_directory,
    clean_leftovers,
    inside,
    is_run_folder,
    video_destination,
    write_marker,
)
from geofence_mujoco.runs.resources import MAX_RUN_MEMORY_BYTES, estimate_run
from geofence_mujoco.sweep.store import ResultStore
from test_fuzz import assert_contract, snapshot
from test_sweep import SMALL_SWEEP, write_sweep

FAST = ["--no-video", "--no-progress", "--set", "duration=0.5"]
TINY_VIDEO = ["--set", "video.enabled=true", "--set", "video.width=64", "--set", "video.height=64",
              "--set", "video.fps=4", "--set", "duration=0.5", "--no-progress"]  # fmt: skip


def run_cli(args, capsys):
    code = main([str(a) for a in args])
    captured = capsys.readouterr()
    assert_contract(code, captured.err)
    return code, captured.out, captured.err


@pytest.fixture
def scenario_file(write_scenario):
    return write_scenario(scenario_dict())


# --- output folders -------------------------------------------------------------------------


@pytest.mark.slow
def test_a_run_folder_is_marked_and_can_be_replaced(scenario_file, tmp_path, capsys):
    out = tmp_path / "run"
    assert run_cli(["run", scenario_file, "--out", out, *FAST], capsys)[0] == 0
    assert is_run_folder(out)
    first = (out / "summary.json").read_text()
    assert run_cli(["run", scenario_file, "--out", out, *FAST, "--set", "duration=1.0"], capsys)[0] == 0
    assert (out / "summary.json").read_text() != first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run", "scenario.yaml"]


@pytest.mark.slow
def test_an_empty_folder_may_be_filled(scenario_file, tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert run_cli(["run", scenario_file, "--out", tmp_path / "empty", *FAST], capsys)[0] == 0
    assert (tmp_path / "empty" / "summary.json").is_file()


@pytest.mark.parametrize("kind", ["folder", "file", "link", "below_file", "dot", "empty", "forged_marker"])
def test_paths_that_are_not_ours_are_refused_and_untouched(kind, scenario_file, tmp_path, capsys):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.tex").write_text("precious")
    (tmp_path / "notes.txt").write_text("precious")
    out = {
        "folder": tmp_path / "mine",
        "file": tmp_path / "notes.txt",
        "link": tmp_path / "link",
        "below_file": tmp_path / "notes.txt" / "run",
        "dot": ".",
        "empty": "",
        "forged_marker": tmp_path / "forged",
    }[kind]
    if kind == "link":
        os.symlink(tmp_path / "mine", tmp_path / "link")
    if kind == "forged_marker":
        (tmp_path / "forged").mkdir()
        (tmp_path / "forged" / MARKER_NAME).write_text("not json")
        (tmp_path / "forged" / "data.csv").write_text("1,2")
    before = snapshot(tmp_path)
    for sub in ("run", "compare"):
        code, _, err = run_cli([sub, scenario_file, "--out", out, *FAST], capsys)
        assert code == 2 and "--out" in err
    assert snapshot(tmp_path) == before


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_an_unwritable_parent_is_exit_2(scenario_file, tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    try:
        code, _, err = run_cli(["run", scenario_file, "--out", locked / "run", *FAST], capsys)
    finally:
        locked.chmod(0o755)
    assert code == 2 and "permission" in err


@pytest.mark.slow
def test_leftovers_of_killed_runs_are_cleaned_and_nothing_else(scenario_file, tmp_path, capsys):
    dead = 2**22 + 12345  # above the default pid_max, so no process has it
    staging = tmp_path / f".run.geofence-mujoco-staging-{dead}-abc123"
    old = tmp_path / f".prev.geofence-mujoco-old-{dead}-xyz789"
    legacy_old = tmp_path / f".prev1.geofence-mujoco-old-{dead}-xyz789"
    legacy_staging = tmp_path / f".run.geofence-mujoco-staging-{dead}-legacy"
    alive = tmp_path / f".run.geofence-mujoco-staging-{os.getppid()}-live00"
    lookalike = tmp_path / f".run.geofence-mujoco-staging-{dead}-user00"
    copied = tmp_path / f".run.geofence-mujoco-staging-{dead}-copy00"
    for folder in (staging, old / "previous", legacy_old, legacy_staging, alive, lookalike, copied):
        folder.mkdir(parents=True)
        (folder / "summary.json").write_text("{}")
    for folder in (staging, alive):
        write_marker(folder, kind="staging", self=folder.name)
    write_marker(copied, kind="staging", self=staging.name)  # a marker copied from elsewhere
    write_marker(old, kind="old", self=old.name, name="prev")
    for folder in (legacy_old, legacy_staging):
        (folder / MARKER_NAME).write_text(json.dumps({"tool": "geofence-mujoco", "format": 1}))
    assert run_cli(["run", scenario_file, "--out", tmp_path / "run", *FAST], capsys)[0] == 0
    assert not staging.exists()
    assert not old.exists() and (tmp_path / "prev" / "summary.json").is_file()  # restored, not lost
    assert not legacy_old.exists() and (tmp_path / "prev1" / "summary.json").is_file()
    assert alive.exists() and lookalike.exists() and copied.exists() and legacy_staging.exists()


def test_a_killed_commit_is_recovered_by_the_next_run(tmp_path):
    target = tmp_path / "run"
    with atomic_directory(target) as staging:
        (staging / "a.txt").write_text("first")
    with pytest.raises(KeyboardInterrupt), atomic_directory(target) as staging:
        (staging / "a.txt").write_text("second")
        raise KeyboardInterrupt
    assert (target / "a.txt").read_text() == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
    assert clean_leftovers(tmp_path) == []


@pytest.mark.slow
def test_scenario_video_paths_stay_inside_and_survive_the_commit(write_scenario, tmp_path, capsys):
    path = write_scenario(scenario_dict(video={"enabled": True, "path": "videos/clip.mp4"}))
    out = tmp_path / "run"
    assert run_cli(["run", path, "--out", out, *TINY_VIDEO], capsys)[0] == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["video"]["path"] == str(out / "videos" / "clip.mp4")
    assert (out / "videos" / "clip.mp4").stat().st_size > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run", "scenario.yaml"]


@pytest.mark.slow
def test_video_flag_inside_the_run_folder_survives_and_outside_goes_there(scenario_file, tmp_path, capsys):
    out = tmp_path / "run"
    assert (
        run_cli(["run", scenario_file, "--out", out, "--video", out / "v.mp4", *TINY_VIDEO], capsys)[0] == 0
    )
    assert (out / "v.mp4").stat().st_size > 0
    elsewhere = tmp_path / "shows" / "v.mp4"
    assert run_cli(["run", scenario_file, "--out", out, "--video", elsewhere, *TINY_VIDEO], capsys)[0] == 0
    assert elsewhere.stat().st_size > 0 and not (out / "video.mp4").exists()
    assert json.loads((out / "summary.json").read_text())["video"]["path"] == str(elsewhere)
    assert [p.name for p in (tmp_path / "shows").iterdir()] == ["v.mp4"]


@pytest.mark.parametrize("bad", ["../../x/up.mp4", "/tmp/up.mp4", "a/../../b.mp4", "v.avi", "a\\b.mp4"])
def test_scenario_video_paths_outside_the_run_folder_are_refused(bad, write_scenario, capsys):
    path = write_scenario(scenario_dict(video={"path": bad}))
    code, _, err = run_cli(["check", path], capsys)
    assert code == 2 and "video.path" in err and "--video" in err


def test_video_with_no_video_is_a_usage_error(scenario_file, tmp_path, capsys):
    code, _, err = run_cli(["run", scenario_file, "--video", tmp_path / "v.mp4", "--no-video"], capsys)
    assert code == 2 and "--no-video" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scenario.yaml"]


@pytest.mark.parametrize("name", ["khepera_experiment", "khepera_general_cw", "compare_baseline"])
def test_shipped_scenarios_never_write_the_showcase_videos(name, tmp_path):
    scenario = parse_scenario(yamlio.load((SCENARIOS / f"{name}.yaml").read_text()))
    out = tmp_path / "runs" / name
    rel, external = video_destination(None, scenario.video.path, out, "video.mp4")
    assert external is None and inside(out / rel, out) == rel


# --- exit codes and messages --------------------------------------------------------------


def test_usage_errors_are_one_line_exit_2(capsys):
    for argv in (["run"], ["nope"], ["check", "x.yaml", "--bogus"], []):
        code, out, err = run_cli(argv, capsys)
        assert code == 2 and "usage:" not in err and out == ""


def test_debug_shows_the_traceback_of_an_unexpected_error(scenario_file, monkeypatch, capsys):
    def broken(*_args, **_kwargs):
        raise ZeroDivisionError("boom")

    monkeypatch.setattr("geofence_mujoco.runs.check_report.a_priori", broken)
    code = main(["check", str(scenario_file)])
    err = capsys.readouterr().err
    assert code == 3 and "unexpected ZeroDivisionError: boom" in err and "--debug" in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert main(["check", str(scenario_file), "--debug"]) == 3
    assert "Traceback" in capsys.readouterr().err


def test_values_in_messages_are_shortened():
    assert len(shorten("x" * 10_000)) <= 100
    assert len(str(ConfigError("field", list(range(10_000)), "bad"))) < 200


def test_check_json_is_strict_json(scenario_file, capsys):
    code, out, _ = run_cli(["check", scenario_file, "--json"], capsys)

    def refuse(name):
        raise AssertionError(f"non-JSON constant {name}")

    report = json.loads(out, parse_constant=refuse)
    assert code == 0 and report["omega_wheel_max_radps"] is None  # infinite wheel limit


# --- parsing ---------------------------------------------------------------------------------


def test_yaml_12_numbers_booleans_and_sexagesimals():
    assert yamlio.load("a: 1e-3\nb: 1:30\nc: yes\nd: true\ne: 017\nf: .inf") == {
        "a": 1e-3, "b": "1:30", "c": "yes", "d": True, "e": 17, "f": math.inf,
    }  # fmt: skip


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("a: 1\na: 2\n", "duplicate key"),
        ("a: 1e400\n", "double range"),
        ("a: !!timestamp x\n", "cannot build"),
        ("a: !!map [1]\n", "expected a mapping"),
        ("a: " + "9" * 30 + "\n", "out of range"),
        ("a: " + "[" * 100 + "]" * 100 + "\n", "nested deeper"),
        (
            "a: &x [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n"
            + "".join(
                f"{k}: &{k} [" + ", ".join([f"*{p}"] * 10) + "]\n"
                for p, k in zip("xbcd", "bcde", strict=True)
            ),
            "aliases",
        ),
    ],
)
def test_yaml_limits(text, needle):
    with pytest.raises(yaml.YAMLError, match=needle):
        yamlio.load(text)


def test_an_oversized_file_is_refused_before_parsing(tmp_path, capsys):
    path = tmp_path / "big.yaml"
    path.write_text("# " + "x" * yamlio.MAX_INPUT_BYTES + "\n")
    code, _, err = run_cli(["check", path], capsys)
    assert code == 2 and "larger than" in err


def test_saved_scenario_reads_back_under_yaml_12(tmp_path, capsys):
    path = tmp_path / "scenario.yaml"
    path.write_text(yamlio.dump(scenario_dict(name="1e3")))
    assert "name: '1e3'" in path.read_text()
    out = tmp_path / "run"
    assert run_cli(["run", path, "--out", out, *FAST], capsys)[0] == 0
    assert parse_scenario(yamlio.load((out / "scenario.yaml").read_text())).name == "1e3"


@pytest.mark.parametrize(
    ("update", "field"),
    [
        ({"geometry": {"orbit": {"radius": 1e308}}}, "geometry.orbit.radius"),
        ({"controller": {"kappa": 1e308}}, "controller.kappa"),
        ({"controller": {"rate_hz": 5e-324}}, "controller.rate_hz"),
        ({"robot": {"wheel_speed_limit": 1e308}}, "robot.wheel_speed_limit"),
        ({"sensors": {"latency_steps": 10**9}}, "sensors.latency_steps"),
    ],
)
def test_every_number_has_a_maximum_and_the_right_field_is_blamed(update, field, write_scenario, capsys):
    code, _, err = run_cli(["check", write_scenario(scenario_dict(**update))], capsys)
    assert code == 2 and f"{field} =" in err and "<=" in err


def test_an_integer_past_the_double_range_is_a_field_error_not_an_overflow():
    data = scenario_dict(robot={"start": {"x": 10**400, "y": 0.0, "heading_deg": 0.0}})
    with pytest.raises(ConfigError, match="robot.start.x"):
        parse_scenario(data)


# --- numerics --------------------------------------------------------------------------------


def test_a_start_at_the_pole_is_infeasible_with_the_reason(write_scenario, tmp_path, capsys):
    path = write_scenario(
        scenario_dict(
            controller={"root": "large"}, robot={"start": {"x": -0.5, "y": 0.0, "heading_deg": 0.0}}
        )
    )
    for argv in (["check", path], ["run", path, "--out", tmp_path / "o", *FAST]):
        code, _, err = run_cli(argv, capsys)
        assert code == 1 and "pole" in err
    assert not (tmp_path / "o").exists()


def test_a_start_a_little_off_the_pole_is_judged_by_its_error(write_scenario, capsys):
    start = {"x": -0.5 + 2e-3, "y": 0.0, "heading_deg": 0.0}
    code, out, _ = run_cli(
        [
            "check",
            write_scenario(scenario_dict(controller={"root": "large"}, robot={"start": start})),
            "--json",
        ],
        capsys,
    )
    assert code == 1 and json.loads(out)["E0"] > 100


@pytest.mark.parametrize("gap", [1e-8, 1e-5, 1e-4])
def test_a_fence_that_nearly_touches_the_orbit_is_refused(gap, write_scenario, capsys):
    data = scenario_dict(geometry={"fence": {"radius": 1.5 + gap}}, robot={"start": {"x": 0.0, "y": -1.0}})
    code, _, err = run_cli(["check", write_scenario(data)], capsys)
    assert code == 2 and "gap" in err and "geometry.fence.radius" in err


def test_a_gap_of_a_thousandth_orbit_radius_still_runs_cleanly():
    """README "Geometry limits": at a gap of 1e-3 orbit radii the loop still runs cleanly."""
    from geofence_mujoco.core.feasibility import heading_window
    from geofence_mujoco.loop.assembly import make_law
    from geofence_mujoco.runs.runner import run_scenario

    data = scenario_dict(duration=5.0, geometry={"fence": {"radius": 1.5 + 1.1e-3}})
    data["robot"]["start"] = {"x": -1.0, "y": 0.0, "heading_deg": 0.0}
    window = heading_window(make_law(parse_scenario(data)), -1.0, 0.0)
    data["robot"]["start"]["heading_deg"] = math.degrees(window.best_heading_rad)
    summary = run_scenario(parse_scenario(data), None, progress=False).summary
    assert summary.contained and summary.status == "ok"
    assert summary.max_E_over_delta_T < 1.0 and summary.clamped_steps == 0
    assert 0.0 < summary.min_fence_margin_m < 2.2e-3


def test_coordinates_too_large_for_the_gap_are_refused():
    offset = 1e15
    with pytest.raises(GeometryError, match="double precision"):
        GeofenceGeometry(Circle((offset, 0.0), 1.0), Circle((offset + 0.5, 0.0), math.sqrt(2.5)))
    GeofenceGeometry(Circle((1e3, 0.0), 1.0), Circle((1e3 + 0.5, 0.0), math.sqrt(2.5)))


# --- resources -----------------------------------------------------------------------------


def test_a_run_past_the_memory_limit_is_refused_before_it_starts(write_scenario, tmp_path, capsys):
    data = scenario_dict(duration=3600.0, controller={"rate_hz": 10000})
    assert estimate_run(parse_scenario(data), video=False).memory_bytes > MAX_RUN_MEMORY_BYTES
    start = time.monotonic()
    code, _, err = run_cli(["run", write_scenario(data), "--out", tmp_path / "o", "--no-video"], capsys)
    assert code == 2 and "GB" in err and "rate_hz" in err
    assert time.monotonic() - start < 5.0 and not (tmp_path / "o").exists()


def test_a_run_past_the_time_limit_is_refused_and_a_long_one_announced(capsys):
    shipped = SCENARIOS / "khepera_experiment.yaml"
    code, _, err = run_cli(["check", shipped, "--set", "physics.timestep=2e-6", "--set", "duration=3600",
                            "--set", "controller.rate_hz=500"], capsys)  # fmt: skip
    assert code == 2 and "physics.timestep" in err and " h " in err
    code, out, _ = run_cli(["check", shipped, "--json", "--set", "physics.timestep=1e-5"], capsys)
    assert code == 0 and json.loads(out)["estimate_time_s"] > 60


# --- sweeps --------------------------------------------------------------------------------


def _small_sweep(tmp_path, **changes):
    return write_sweep(tmp_path, {**SMALL_SWEEP, "samples": 1, "grid": {}, "groups": [], **changes})


def test_sweep_refuses_a_folder_that_is_not_a_sweep_folder(tmp_path, capsys):
    path = _small_sweep(tmp_path)
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "parts").mkdir()
    (tmp_path / "mine" / "keep.txt").write_text("precious")
    before = snapshot(tmp_path / "mine")
    for extra in ([], ["--restart"]):
        assert command.main([str(path), "--out", str(tmp_path / "mine"), "--workers", "1", *extra]) == 2
        assert_contract(2, capsys.readouterr().err)
    assert snapshot(tmp_path / "mine") == before


@pytest.mark.parametrize("manifest", ["[1, 2]", "{not json", '{"digest": 5}'])
def test_sweep_manifest_that_is_not_an_object_is_exit_2(manifest, tmp_path, capsys):
    path = _small_sweep(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "sweep.json").write_text(manifest)
    assert command.main([str(path), "--out", str(out), "--workers", "1", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert_contract(2, err)
    assert "sweep.json" in err


@pytest.mark.slow
@pytest.mark.parametrize("damage", ["empty", "garbage"])
def test_corrupt_parts_are_exit_2_with_a_restart_hint_and_restart_recovers(damage, tmp_path, capsys):
    path = _small_sweep(tmp_path, samples=3)
    out = tmp_path / "out"
    args = [str(path), "--out", str(out), "--workers", "1", "--no-progress"]
    assert command.main(args) == 0
    store = ResultStore(out)
    (out / "parts").mkdir(exist_ok=True)
    part = out / "parts" / "part-000007.parquet"
    part.write_bytes(b"" if damage == "empty" else b"PAR1 this is not parquet")
    assert command.main(args) == 2
    err = capsys.readouterr().err
    assert_contract(2, err)
    assert "--restart" in err and "part-000007" in err
    assert command.main([*args, "--restart"]) == 0
    assert len(store.load()) == 3


def test_a_fixed_set_value_is_blamed_on_set_not_on_a_grid_level(tmp_path, capsys):
    path = write_sweep(tmp_path, {**SMALL_SWEEP, "set": {"duration": -1}})
    assert command.main([str(path), "--check"]) == 2
    err = capsys.readouterr().err
    assert "set.duration" in err and "grid." not in err.split(":")[1]


@pytest.mark.slow
def test_sweep_workers_exit_when_their_parent_is_killed(tmp_path):
    script = textwrap.dedent(
        """
        import multiprocessing, os, sys, time
        from concurrent.futures import ProcessPoolExecutor
        from geofence_mujoco.sweep.execute import ignore_interrupts

        def pid_then_sleep(_):
            time.sleep(120)

        def worker_pid(_):
            return os.getpid()

        if __name__ == "__main__":
            pool = ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn"),
                                       initializer=ignore_interrupts)
            pids = sorted(set(pool.map(worker_pid, range(8))))
            print(" ".join(map(str, pids)), flush=True)
            for _ in range(2):
                pool.submit(pid_then_sleep, 0)
            time.sleep(120)
        """
    )
    (tmp_path / "parent.py").write_text(script)
    parent = subprocess.Popen(
        [sys.executable, str(tmp_path / "parent.py")], stdout=subprocess.PIPE, text=True
    )
    try:
        pids = [int(p) for p in parent.stdout.readline().split()]
        assert pids
        time.sleep(0.5)
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait(timeout=10)
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and any(_alive(p) for p in pids):
            time.sleep(0.2)
        assert not any(_alive(p) for p in pids)
        assert parent.stdout.read() == ""  # the pipe closed: no worker holds it
    finally:
        if parent.poll() is None:
            parent.kill()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as fh:
        return fh.read().split()[2] != "Z"
