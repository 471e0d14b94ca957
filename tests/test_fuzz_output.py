"""Issue 17, output folders: nothing a user keeps is lost, and every refusal comes before the work.

Run and compare folders are bound to their marker's manifest; the default roots never nest;
``..``, long names, mount points, the current and home folders, full disks, video paths
through a product file, too many workers and a second writer are refused with one line.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from conftest import scenario_dict
from geofence_mujoco.config.loading import parse_scenario
from geofence_mujoco.errors import ConfigError, OutputError
from geofence_mujoco.runs.compare import compare_products
from geofence_mujoco.runs.output import MAPS_ROOT as MAP_ROOT
from geofence_mujoco.runs.output import (
    MARKER_NAME,
    atomic_directory,
    clean_leftovers,
    default_out,
    lock_path,
    manifest,
    replace_refusal,
    short_tag,
)
from geofence_mujoco.runs.output import SWEEPS_ROOT as SWEEP_ROOT
from geofence_mujoco.runs.runner import RUN_PRODUCTS, run_scenario
from geofence_mujoco.video.encode import written_by_this_tool
from test_fuzz import snapshot
from test_hardening import FAST, TINY_VIDEO, run_cli


@pytest.fixture
def scenario_file(write_scenario):
    return write_scenario(scenario_dict())


@pytest.fixture
def run_folder(scenario_file, tmp_path, capsys):
    out = tmp_path / "r1"
    assert run_cli(["run", scenario_file, "--out", out, *FAST], capsys)[0] == 0
    return out


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if a simulation starts (the refusal must come before it)."""

    def refuse(*_args, **_kwargs):
        raise AssertionError("the simulation started before the refusal")

    monkeypatch.setattr("geofence_mujoco.runs.runner.simulate", refuse)
    monkeypatch.setattr("geofence_mujoco.runs.compare.simulate", refuse)


@pytest.fixture
def tiny_mount(tmp_path):
    """An empty 64 KiB tmpfs (root only; skipped where it cannot be mounted)."""
    point = tmp_path / "mnt"
    point.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a tmpfs needs root")
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(point)], capture_output=True
    )
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.decode().strip()}")
    yield point
    subprocess.run(["umount", str(point)], check=False)


# --- row 1: a rerun never deletes what the tool did not write ---------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("added", ["notes.txt", "analysis/fit.py", "empty_folder/"])
def test_a_rerun_over_files_the_user_added_is_refused_and_keeps_them(
    added, scenario_file, run_folder, capsys
):
    target = run_folder / added
    if added.endswith("/"):
        target.mkdir()
    else:
        target.parent.mkdir(exist_ok=True)
        target.write_text("precious")
    before = snapshot(run_folder.parent)
    for sub in ("run", "compare"):
        code, _, err = run_cli([sub, scenario_file, "--out", run_folder, *FAST], capsys)
        assert code == 2 and "--out" in err and added.split("/")[0] in err
    assert snapshot(run_folder.parent) == before


def test_a_product_the_user_edited_counts_as_theirs(scenario_file, run_folder, capsys):
    summary = run_folder / "summary.json"
    summary.write_text(summary.read_text().replace('"', "'", 1))  # same size, other bytes
    before = snapshot(run_folder.parent)
    code, _, err = run_cli(["run", scenario_file, "--out", run_folder, *FAST], capsys)
    assert code == 2 and "summary.json" in err
    assert snapshot(run_folder.parent) == before


@pytest.mark.slow
def test_a_deleted_product_does_not_block_the_rerun(scenario_file, run_folder, capsys):
    (run_folder / "errors.png").unlink()
    assert run_cli(["run", scenario_file, "--out", run_folder, *FAST], capsys)[0] == 0
    assert (run_folder / "errors.png").is_file()


@pytest.mark.slow
def test_a_copied_marker_does_not_make_a_users_folder_replaceable(
    scenario_file, run_folder, tmp_path, capsys
):
    mine = tmp_path / "mine"
    mine.mkdir()
    shutil.copy(run_folder / MARKER_NAME, mine / MARKER_NAME)
    shutil.copy(run_folder / "log.csv", mine / "log.csv")  # even with one genuine product beside
    (mine / "thesis.tex").write_text("precious")
    before = snapshot(tmp_path)
    for sub in ("run", "compare"):
        code, _, err = run_cli([sub, scenario_file, "--out", mine, *FAST], capsys)
        assert code == 2 and "thesis.tex" in err
    assert snapshot(tmp_path) == before


def test_a_forged_marker_listing_nothing_protects_nothing_of_the_tool(tmp_path):
    forged = tmp_path / "forged"
    forged.mkdir()
    (forged / MARKER_NAME).write_text(json.dumps({"tool": "geofence-mujoco", "format": 2, "files": {}}))
    (forged / "data.csv").write_text("1,2")
    assert "data.csv" in replace_refusal(forged)
    with pytest.raises(OutputError, match="data.csv"), atomic_directory(forged):
        pass
    assert (forged / "data.csv").read_text() == "1,2"


def test_a_first_format_marker_is_replaceable_only_when_it_is_all_there_is(scenario_file, tmp_path, capsys):
    legacy = tmp_path / "legacy"
    legacy.mkdir()
    (legacy / MARKER_NAME).write_text(json.dumps({"tool": "geofence-mujoco", "format": 1}))
    (legacy / "summary.json").write_text("{}")
    code, _, err = run_cli(["run", scenario_file, "--out", legacy, *FAST], capsys)
    assert code == 2 and "older geofence-mujoco" in err and "remove it yourself" in err
    assert (legacy / "summary.json").read_text() == "{}"
    (legacy / "summary.json").unlink()
    assert run_cli(["run", scenario_file, "--out", legacy, *FAST], capsys)[0] == 0
    assert (legacy / "log.csv").is_file()


@pytest.mark.slow
def test_the_manifest_lists_exactly_the_run_folders_products(run_folder):
    marker = json.loads((run_folder / MARKER_NAME).read_text())
    assert marker["format"] == 2 and marker["files"] == manifest(run_folder)
    assert sorted(marker["files"]) == sorted(RUN_PRODUCTS)
    assert sorted(p.name for p in run_folder.iterdir()) == sorted([*RUN_PRODUCTS, MARKER_NAME])


@pytest.mark.slow
def test_a_comparison_folder_holds_exactly_its_products(scenario_file, tmp_path, capsys):
    out = tmp_path / "cmp"
    assert run_cli(["compare", scenario_file, "--out", out, *FAST], capsys)[0] == 0
    written = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    labels = sorted(p.name for p in out.iterdir() if p.is_dir())
    assert written == sorted([*compare_products(labels), MARKER_NAME])
    assert run_cli(["compare", scenario_file, "--out", out, *FAST], capsys)[0] == 0


# --- row 2: default roots never nest ---------------------------------------------------------


@pytest.mark.parametrize("name", ["sweeps", "Sweeps", "MAPS", "maps", "sWeEpS"])
def test_default_run_folders_never_are_the_sweep_or_map_root(name):
    roots = {str(SWEEP_ROOT).casefold(), str(MAP_ROOT).casefold()}
    for folder in (default_out(name), default_out(name, "-compare")):
        assert str(folder).casefold() not in roots
        assert folder.parent == Path("runs")
    assert default_out("khepera") == Path("runs") / "khepera"


@pytest.mark.parametrize("name", ["x", "X-Compare", "x-compare", "x-compare-compare", "sweeps"])
def test_a_run_never_lands_in_another_scenarios_comparison_folder(name):
    run_folder = default_out(name)
    others = {str(default_out(stem, "-compare")).casefold() for stem in ("x", "X", "x-compare", "sweeps")}
    assert str(run_folder).casefold() not in others
    assert default_out("x-compare") == Path("runs") / "x-compare-run"


def test_a_scenario_named_sweeps_runs_beside_the_sweep_root(write_scenario, tmp_path, monkeypatch, capsys):
    path = write_scenario({k: v for k, v in scenario_dict().items() if k != "name"})
    named = path.with_name("sweeps.yaml")
    path.rename(named)
    monkeypatch.chdir(tmp_path)
    code, out, _ = run_cli(["run", named, *FAST], capsys)
    assert code == 0 and "runs/sweeps-run" in out
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == ["sweeps-run"]


# --- row 3: '..' and abandoned folders ---------------------------------------------------------


@pytest.mark.slow
def test_dot_dot_into_a_run_folder_replaces_it_cleanly(scenario_file, run_folder, tmp_path, capsys):
    code, out, _ = run_cli(["run", scenario_file, "--out", f"{run_folder}/../r1", *FAST], capsys)
    assert code == 0 and str(run_folder) in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r1", "scenario.yaml"]
    assert replace_refusal(run_folder) is None


@pytest.mark.slow
def test_dot_dot_through_a_missing_folder_creates_nothing_on_the_way(scenario_file, tmp_path, capsys):
    assert run_cli(["run", scenario_file, "--out", tmp_path / "nonexist" / ".." / "x", *FAST], capsys)[0] == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scenario.yaml", "x"]


def test_a_failed_run_leaves_none_of_the_folders_it_created(write_scenario, tmp_path, capsys):
    pole = scenario_dict(
        controller={"root": "large"}, robot={"start": {"x": -0.5, "y": 0.0, "heading_deg": 0.0}}
    )
    path = write_scenario(pole)
    code, _, err = run_cli(["run", path, "--out", tmp_path / "a" / "b" / "c", *FAST], capsys)
    assert code == 1 and "pole" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scenario.yaml"]


# --- row 4: OS errors are exit 2, before the simulation where they can be ----------------------


def test_a_full_disk_is_exit_2_and_leaves_nothing(scenario_file, tmp_path, monkeypatch, capsys):
    def full(*_args, **_kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr("geofence_mujoco.runs.runner.write_csv", full)
    code, _, err = run_cli(["run", scenario_file, "--out", tmp_path / "new" / "r", *FAST], capsys)
    assert code == 2 and "--out" in err and "No space left" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scenario.yaml"]


def test_a_real_full_disk_is_exit_2_and_leaves_nothing(scenario_file, tiny_mount, capsys):
    code, _, err = run_cli(["run", scenario_file, "--out", tiny_mount / "r", *FAST], capsys)
    assert code == 2 and "No space left" in err
    assert list(tiny_mount.iterdir()) == []


def test_a_name_past_the_limit_is_refused_before_the_simulation(
    scenario_file, tmp_path, no_simulation, capsys
):
    for out in (tmp_path / ("a" * 256), tmp_path / ("b" * 256) / "r"):
        code, _, err = run_cli(["run", scenario_file, "--out", out, *FAST], capsys)
        assert code == 2 and "256 bytes" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scenario.yaml"]


@pytest.mark.slow
def test_a_name_at_the_limit_is_written_and_replaced(scenario_file, tmp_path, capsys):
    out = tmp_path / ("r" * 255)
    for _ in range(2):
        assert run_cli(["run", scenario_file, "--out", out, *FAST], capsys)[0] == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([out.name, "scenario.yaml"])
    assert len(os.fsencode(lock_path(out).name)) <= 255


def test_shortened_names_fit_and_stay_distinct():
    a, b = short_tag("x" * 300 + "a", 40), short_tag("x" * 300 + "b", 40)
    assert a != b and len(a.encode()) <= 215 and short_tag("short", 40) == "short"
    assert len(short_tag("é" * 200, 40).encode()) <= 215


@pytest.mark.slow
def test_a_path_through_a_product_file_is_refused_up_front(scenario_file, run_folder, no_simulation, capsys):
    code, _, err = run_cli(["run", scenario_file, "--out", run_folder / "summary.json" / "x", *FAST], capsys)
    assert code == 2 and "is a file" in err


# --- row 5: a mount point --------------------------------------------------------------------


def test_a_mount_point_is_refused_before_the_simulation(scenario_file, tiny_mount, no_simulation, capsys):
    code, _, err = run_cli(["run", scenario_file, "--out", tiny_mount, *FAST], capsys)
    assert code == 2 and "mount point" in err
    assert list(tiny_mount.iterdir()) == []
    assert sorted(p.name for p in tiny_mount.parent.iterdir()) == ["mnt", "scenario.yaml"]


# --- row 6: a video path through a product file ------------------------------------------------


@pytest.mark.parametrize("bad", ["trajectory.png/v.mp4", "summary.json/v.mp4", f"{MARKER_NAME}/v.mp4"])
def test_a_video_path_through_a_product_is_refused_before_the_simulation(
    bad, write_scenario, tmp_path, no_simulation, capsys
):
    path = write_scenario(scenario_dict(video={"path": bad}))
    code, _, err = run_cli(["run", path, "--out", tmp_path / "r", *TINY_VIDEO], capsys)
    assert code == 2 and "video.path" in err and bad.split("/")[0] in err
    code, _, err = run_cli(
        ["run", path, "--out", tmp_path / "r", *TINY_VIDEO, "--video", tmp_path / "r" / bad], capsys
    )
    assert code == 2 and "--video" in err
    assert not (tmp_path / "r").exists()


def test_a_comparison_video_through_compare_json_is_refused(write_scenario, tmp_path, no_simulation, capsys):
    path = write_scenario(scenario_dict(video={"path": "compare.json/v.mp4"}))
    code, _, err = run_cli(["compare", path, "--out", tmp_path / "c", *TINY_VIDEO], capsys)
    assert code == 2 and "video.path" in err and "compare.json" in err


# --- row 13: workers ---------------------------------------------------------------------------


def test_too_many_workers_are_refused_before_the_simulation(scenario_file, tmp_path, no_simulation, capsys):
    for workers in ("1000", "0"):
        code, _, err = run_cli(
            ["run", scenario_file, "--out", tmp_path / "r", "--workers", workers, *FAST], capsys
        )
        assert code == 2 and "--workers" in err
    scenario = parse_scenario(scenario_dict())
    with pytest.raises(ConfigError, match="workers"):
        run_scenario(scenario, tmp_path / "r", workers=10_000)
    assert not (tmp_path / "r").exists()


# --- row 15: one writer at a time --------------------------------------------------------------


@pytest.mark.slow
def test_a_second_writer_of_one_folder_is_refused(scenario_file, tmp_path, capsys):
    target = tmp_path / "r"
    with atomic_directory(target) as staging:
        (staging / "a.txt").write_text("first")
        for sub in ("run", "compare"):
            code, _, err = run_cli([sub, scenario_file, "--out", target, *FAST], capsys)
            assert code == 2 and "another geofence-mujoco process" in err
    assert (target / "a.txt").read_text() == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r", "scenario.yaml"]  # no lock left
    shutil.rmtree(target)
    assert run_cli(["run", scenario_file, "--out", target, *FAST], capsys)[0] == 0


def test_the_lock_is_held_from_before_the_simulation(scenario_file, tmp_path, monkeypatch):
    target = tmp_path / "r"
    seen = []

    def probe(*_args, **_kwargs):
        seen.append(lock_path(target).exists())
        raise KeyboardInterrupt

    monkeypatch.setattr("geofence_mujoco.runs.runner.simulate", probe)
    with pytest.raises(KeyboardInterrupt):
        run_scenario(parse_scenario(scenario_dict()), target)
    assert seen == [True]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scenario.yaml"]


# --- row 21: the current folder, its parents, home, root ---------------------------------------


@pytest.mark.slow
def test_the_current_folder_and_above_are_refused(scenario_file, run_folder, tmp_path, monkeypatch, capsys):
    inner = run_folder / "inner"
    monkeypatch.chdir(run_folder)
    before = snapshot(tmp_path)
    for out in (str(run_folder), os.getcwd(), "../r1", str(tmp_path)):
        code, _, err = run_cli(["run", scenario_file, "--out", out, *FAST], capsys)
        assert code == 2 and "current folder" in err, out
    assert snapshot(tmp_path) == before and not inner.exists()


def test_the_home_folder_and_root_are_refused(scenario_file, run_folder, monkeypatch, no_simulation, capsys):
    monkeypatch.setenv("HOME", str(run_folder))
    code, _, err = run_cli(["run", scenario_file, "--out", run_folder, *FAST], capsys)
    assert code == 2 and "home folder" in err
    code, _, err = run_cli(["run", scenario_file, "--out", "/", *FAST], capsys)
    assert code == 2 and "--out" in err


# --- leftovers ---------------------------------------------------------------------------------


@pytest.mark.slow
def test_a_swap_that_fails_restores_the_previous_run(scenario_file, run_folder, monkeypatch, capsys):
    before = snapshot(run_folder)
    real_replace = os.replace

    def failing(src, dst):
        if Path(dst) == run_folder and ".geofence-mujoco-staging-" in str(src):
            raise OSError(errno.EIO, os.strerror(errno.EIO))
        real_replace(src, dst)

    monkeypatch.setattr("geofence_mujoco.runs.output.os.replace", failing)
    code, _, err = run_cli(
        ["run", scenario_file, "--out", run_folder, *FAST, "--set", "duration=1.0"], capsys
    )
    assert code == 2 and "Input/output error" in err
    assert snapshot(run_folder) == before
    assert sorted(p.name for p in run_folder.parent.iterdir()) == ["r1", "scenario.yaml"]
    assert clean_leftovers(run_folder.parent) == []


@pytest.mark.slow
def test_video_flag_never_replaces_a_file_of_the_users(scenario_file, tmp_path, capsys):
    mine = tmp_path / "my.mp4"
    mine.write_bytes(b"precious")
    code, _, err = run_cli(
        ["run", scenario_file, "--out", tmp_path / "r1", "--video", mine, *TINY_VIDEO], capsys
    )
    assert code == 2 and "--video" in err and "did not write" in err
    assert mine.read_bytes() == b"precious" and not (tmp_path / "r1").exists()
    ours = tmp_path / "ours.mp4"
    for out in ("r2", "r3"):  # the second run replaces the video the first one wrote
        code, _, err = run_cli(
            ["run", scenario_file, "--out", tmp_path / out, "--video", ours, *TINY_VIDEO], capsys
        )
        assert code == 0, err
    assert written_by_this_tool(ours)
