"""Sweeps and maps under hostile conditions: foreign files, mixed rows, budgets, locks, signals."""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from conftest import SCENARIOS, scenario_dict
from geofence_mujoco.cli import map as map_cli
from geofence_mujoco.cli import sweep as command
from geofence_mujoco.config.schema import MAX_SEED
from geofence_mujoco.runs.output import folder_lock, lock_path
from geofence_mujoco.runs.resources import max_workers
from geofence_mujoco.sweep import containment_map
from geofence_mujoco.sweep import plan as plan_module
from geofence_mujoco.sweep.driver import run_sweep
from geofence_mujoco.sweep.executors import LocalExecutor
from geofence_mujoco.sweep.plan import plan_sweep
from geofence_mujoco.sweep.spec import load_sweep
from geofence_mujoco.sweep.store import ResultStore
from test_fuzz import assert_contract, snapshot
from test_sweep import SMALL_SWEEP, write_sweep

REPO = Path(__file__).resolve().parents[1]
EXIT_WITHIN_S = 10.0
"""Generous bound on the time from a signal to the exit of an interrupted sweep or map [s]."""


def _sweep(tmp_path, **changes):
    return write_sweep(tmp_path, {**SMALL_SWEEP, "samples": 1, "grid": {}, "groups": [], **changes})


def _args(path, out, *extra):
    return [str(path), "--out", str(out), "--workers", "1", "--no-progress", *extra]


def _interrupted(path, out, n: int = 1) -> None:
    """Save ``n`` executed runs of the sweep at ``path`` into ``out``, then stop like Ctrl-C."""
    seen = []

    def stop(_row):
        seen.append(1)
        if len(seen) == n:
            raise KeyboardInterrupt

    with pytest.raises(Exception, match="runs saved"):
        run_sweep(plan_sweep(load_sweep(path)), out, LocalExecutor(1), progress=False, on_row=stop)


# --- row 1: --restart deletes only what the tool wrote --------------------------------------


@pytest.mark.slow
def test_restart_keeps_files_in_parts_that_the_tool_did_not_write(tmp_path, capsys):
    path = _sweep(tmp_path, samples=3)
    out = tmp_path / "out"
    _interrupted(path, out)
    (out / "parts" / "notes.txt").write_text("mine")
    (out / "parts" / "part-000042.parquet").write_bytes(b"my own bytes")
    (out / "analysis.txt").write_text("also mine")
    assert command.main(_args(path, out, "--restart")) == 0
    assert (out / "parts" / "notes.txt").read_text() == "mine"
    assert (out / "parts" / "part-000042.parquet").read_bytes() == b"my own bytes"
    assert (out / "analysis.txt").read_text() == "also mine"
    assert "kept 1 file(s)" in capsys.readouterr().err
    assert len(ResultStore(out).load()) == 3
    assert command.main(_args(path, out)) == 0  # the kept file does not block a resume


@pytest.mark.slow
@pytest.mark.parametrize("copied", [True, False])
def test_a_copied_or_forged_manifest_does_not_let_restart_delete_user_files(copied, tmp_path, capsys):
    path = _sweep(tmp_path, samples=2)
    source = tmp_path / "real"
    assert command.main(_args(path, source)) == 0
    mine = tmp_path / "mine"
    (mine / "parts").mkdir(parents=True)
    manifest = (source / "sweep.json").read_text() if copied else json.dumps({"digest": "x" * 64})
    (mine / "sweep.json").write_text(manifest)
    (mine / "parts" / "part-000000.parquet").write_bytes(b"precious")
    (mine / "report.md").write_text("my report")
    before = snapshot(mine)
    assert command.main(_args(path, mine, "--restart")) == 2
    assert_contract(2, capsys.readouterr().err)
    assert snapshot(mine) == before


# --- row 9: rows carry the plan digest and run index -----------------------------------------


def test_a_part_from_another_sweep_is_refused_on_resume(tmp_path, capsys):
    path = _sweep(tmp_path, samples=3)
    other = write_sweep(tmp_path, {**SMALL_SWEEP, "samples": 30, "grid": {}, "groups": []}, name="other.yaml")
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    _interrupted(path, out)
    _interrupted(other, elsewhere, n=2)
    for part in sorted((elsewhere / "parts").glob("part-*.parquet")):
        shutil.copy(part, out / "parts" / f"part-0001{part.name[-10:]}")
    assert command.main(_args(path, out)) == 2
    err = capsys.readouterr().err
    assert_contract(2, err)
    assert "part-0001" in err and "not a part this sweep saved" in err


@pytest.mark.parametrize("bad_index", [99, -1, "duplicate"])
def test_rows_outside_the_plan_or_saved_twice_are_refused(bad_index, tmp_path, capsys):
    path = _sweep(tmp_path, samples=3)
    out = tmp_path / "out"
    _interrupted(path, out)
    store = ResultStore(out)
    store._record = store._manifest()
    index = next(iter(store.done())) if bad_index == "duplicate" else bad_index
    store._write_rows("parts/part-000077.parquet", [{"run": index, "cell": 0, "outcome": "contained"}])
    assert command.main(_args(path, out)) == 2
    err = capsys.readouterr().err
    assert_contract(2, err)
    assert "outside this sweep's 3 runs or saved twice" in err


def test_saved_rows_carry_the_plan_digest(tmp_path):
    import pyarrow.parquet as pq

    path = _sweep(tmp_path, samples=2)
    out = tmp_path / "out"
    assert command.main(_args(path, out)) == 0
    digest = plan_sweep(load_sweep(path)).digest
    metadata = pq.read_schema(out / "results.parquet").metadata
    assert metadata[b"geofence_mujoco.plan_digest"].decode() == digest
    assert sorted(pq.read_table(out / "results.parquet").column("run").to_pylist()) == [0, 1]


# --- rows 12, 13, 15: plan budget, --workers cap, one writer per folder -----------------------


def test_a_plan_past_its_budget_is_refused_before_any_scenario_is_built(tmp_path, monkeypatch, capsys):
    def built(*_args, **_kwargs):
        raise AssertionError("a scenario was built")

    monkeypatch.setattr(plan_module, "_plan_run", built)
    path = _sweep(tmp_path, samples=2_000_000)
    start = time.perf_counter()
    assert command.main([str(path), "--check"]) == 2
    err = capsys.readouterr().err
    assert_contract(2, err)
    assert "samples = 2000000" in err and "plan needs about" in err
    assert time.perf_counter() - start < 5.0


def test_a_long_plan_is_announced_with_its_estimate(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(plan_module, "plan_sweep", lambda *a, **k: (_ for _ in ()).throw(KeyboardInterrupt))
    monkeypatch.setattr(command, "plan_sweep", plan_module.plan_sweep)
    path = _sweep(tmp_path, samples=20_000)
    assert command.main([str(path), "--check", "--no-progress"]) == 130
    assert "planning 20000 runs: about" in capsys.readouterr().err


def test_workers_past_the_cap_are_refused(tmp_path, capsys):
    path = _sweep(tmp_path)
    out = tmp_path / "out"
    assert command.main([str(path), "--out", str(out), "--workers", str(max_workers() + 1)]) == 2
    err = capsys.readouterr().err
    assert_contract(2, err)
    assert "--workers" in err and not out.exists()


def test_a_second_sweep_into_a_locked_folder_is_refused(tmp_path, capsys):
    path = _sweep(tmp_path)
    out = tmp_path / "out"
    with folder_lock(lock_path(out), "--out", out):
        assert command.main(_args(path, out)) == 2
        err = capsys.readouterr().err
        assert_contract(2, err)
        assert "another geofence-mujoco process" in err
        assert command.main(_args(path, out, "--report-only")) == 2
    assert not out.exists()
    assert command.main(_args(path, out)) == 0


# --- row 20: report.md tables -----------------------------------------------------------------


def test_axis_labels_with_pipes_and_newlines_keep_the_report_tables_whole(tmp_path):
    noise = {"a|b": {"sensors.position_noise_std": 0.0}, "c\nd": {"sensors.position_noise_std": 0.001}}
    path = _sweep(tmp_path, grid={"noise": noise}, groups=[["noise"]])
    out = tmp_path / "out"
    assert command.main(_args(path, out)) == 0
    lines = (out / "report.md").read_text().splitlines()
    table = [line for line in lines if line.startswith("|")]
    widths = {line.replace("\\|", "").count("|") for line in table}
    assert len(widths) == 1, table
    assert any(line.startswith("| a\\|b |") for line in table)
    assert any(line.startswith("| c d |") for line in table)


# --- rows 10, 11 and the map's OS errors ------------------------------------------------------

MAP_ARGS = ["--resolution", "5", "--headings", "1", "--set", "duration=0.5", "--no-progress"]


@pytest.mark.slow
def test_map_seeds_past_the_largest_seed_are_refused(tmp_path, capsys):
    out = tmp_path / "map"
    argv = [str(SCENARIOS / "khepera_experiment.yaml"), *MAP_ARGS, "--out", str(out)]
    assert map_cli.main([*argv, "--set", f"sensors.seed={MAX_SEED}", "--seeds", "2"]) == 2
    err = capsys.readouterr().err
    assert_contract(2, err)
    assert "--seeds" in err and "sensors.seed" in err and not out.exists()
    assert map_cli.main([*argv, "--set", f"sensors.seed={MAX_SEED - 1}", "--seeds", "2"]) == 0
    seeds = json.loads((out / "map.json").read_text())["seeds"]
    assert seeds == [MAX_SEED - 1, MAX_SEED]


def test_map_past_its_budget_is_refused_before_planning(tmp_path, monkeypatch, capsys):
    def planned(*_args):
        raise AssertionError("the grid was planned")

    monkeypatch.setattr(containment_map, "near_pole_reason", planned)
    argv = [str(SCENARIOS / "khepera_experiment.yaml"), "--resolution", "2001", "--headings", "3600"]
    assert map_cli.main([*argv, "--seeds", "10000", "--out", str(tmp_path / "m")]) == 2
    err = capsys.readouterr().err
    assert_contract(2, err)
    assert "--resolution = 2001" in err and "GB" in err
    argv = [str(SCENARIOS / "khepera_experiment.yaml"), "--resolution", "201", "--headings", "360"]
    assert map_cli.main([*argv, "--out", str(tmp_path / "m")]) == 2
    err = capsys.readouterr().err
    assert_contract(2, err)
    assert "h in this process" in err and "--scheduler" in err
    assert not (tmp_path / "m").exists()


def test_map_on_a_full_disk_is_exit_2_and_leaves_nothing(tmp_path, monkeypatch, capsys):
    def full(*_args, **_kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(containment_map.np, "savez_compressed", full)
    out = tmp_path / "map"
    assert map_cli.main([str(SCENARIOS / "khepera_experiment.yaml"), *MAP_ARGS, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert_contract(2, err.strip().splitlines()[-1])  # after the map's own start-up lines
    assert "No space left on device" in err
    assert os.listdir(tmp_path) == []


def test_map_says_1_seed_not_1_seeds(tmp_path, capsys):
    out = tmp_path / "map"
    assert map_cli.main([str(SCENARIOS / "khepera_experiment.yaml"), *MAP_ARGS, "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "x 1 heading x 1 seed =" in err and "seeds" not in err


# --- row 14: Ctrl-C and SIGTERM stop promptly, save what finished, no traceback ---------------

INTERRUPTIBLE_SWEEP = textwrap.dedent(
    """
    import sys
    import geofence_mujoco.sweep.store as store
    store.FLUSH_SECONDS = 0.0  # save every finished row at once, so the test sees it
    from geofence_mujoco.cli import sweep as command
    sys.exit(command.main(sys.argv[1:]))
    """
)


def _start(argv: list[str], cwd: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO / "src"), os.environ.get("PYTHONPATH", "")])}
    return subprocess.Popen(
        [sys.executable, "-c", INTERRUPTIBLE_SWEEP, *argv],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def _wait_for(predicate, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("executor", "sig", "long_s"), [("local", signal.SIGINT, 200.0), ("batch", signal.SIGTERM, 1800.0)]
)
def test_a_signal_saves_the_finished_runs_and_stops_promptly(executor, sig, long_s, tmp_path):
    # two short runs finish and are saved; the two long ones (about 20 s each) are in progress
    grid = {"duration": [1.0, long_s]}
    base = scenario_dict(controller={"rate_hz": 1000})
    path = write_sweep(tmp_path, {"name": "signals", "base": "base.yaml", "samples": 2, "grid": grid}, base)
    out = tmp_path / "out"
    argv = [str(path), "--out", str(out), "--workers", "2", "--executor", executor, "--no-progress"]
    proc = _start(argv, tmp_path)
    _wait_for(lambda: len(_saved(out)) >= 2, 120)
    time.sleep(0.5)
    os.killpg(proc.pid, sig)  # the whole process group, as a terminal's Ctrl-C does
    sent = time.monotonic()
    _, err = proc.communicate(timeout=120)
    elapsed = time.monotonic() - sent
    assert proc.returncode == 130, err
    assert elapsed < EXIT_WITHIN_S, (elapsed, err)
    assert "Traceback" not in err, err
    assert "2 of 4 runs saved" in err and "rerun the same command to resume" in err
    assert sorted(ResultStore(out).done()) == [0, 1]
    check = _start([*argv, "--check"], tmp_path)
    stdout, err = check.communicate(timeout=120)
    assert check.returncode == 0, err
    assert "2 already saved" in stdout


def _saved(out: Path) -> set[int]:
    try:
        return ResultStore(out).done()
    except Exception:  # the folder is being written
        return set()


SECOND_INTERRUPT = textwrap.dedent(
    """
    import os, signal, time
    from geofence_mujoco.sweep.interrupts import interruptible
    with interruptible():
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)
        except KeyboardInterrupt:
            os.kill(os.getpid(), signal.SIGINT)  # while "saving"
            time.sleep(5)
            print("not reached")
    """
)


def test_a_second_interrupt_exits_at_once():
    env = {**os.environ, "PYTHONPATH": str(REPO / "src")}
    start = time.monotonic()
    done = subprocess.run(
        [sys.executable, "-c", SECOND_INTERRUPT], env=env, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 130, done.stderr
    assert time.monotonic() - start < 4.0
    assert "Traceback" not in done.stderr and "not reached" not in done.stdout
    assert done.stderr.strip() == "interrupted again: exiting now"


def test_a_base_that_is_a_folder_is_named_as_a_folder(tmp_path, capsys):
    (tmp_path / "folder").mkdir()
    sweep = tmp_path / "s.yaml"
    sweep.write_text("name: s\nbase: folder\nsamples: 2\n", encoding="utf-8")
    assert command.main([str(sweep), "--check"]) == 2
    err = capsys.readouterr().err
    assert "base = 'folder'" in err and "is not a regular file" in err and "not found" not in err


def test_check_refuses_an_executor_the_sweep_would_refuse(capsys):
    argv = [str(REPO / "sweeps" / "evidence.yaml"), "--set", "samples=1", "--executor", "batch"]
    assert command.main([*argv, "--check"]) == 2
    err = capsys.readouterr().err
    assert "--executor" in err and "baseline" in err
