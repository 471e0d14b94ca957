"""``geofence-mujoco map``: windows and simulated containment over the fence."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import REPO, scenario_dict
from geofence_mujoco.cli.app import main as cli_main
from geofence_mujoco.config.loading import parse_scenario
from geofence_mujoco.core.feasibility import heading_window
from geofence_mujoco.loop.assembly import build_loop, make_law, robust_setup
from geofence_mujoco.runs.output import MARKER_NAME
from geofence_mujoco.runs.runlog import derive_columns
from geofence_mujoco.runs.runner import make_plant
from geofence_mujoco.sweep import containment_map

SMALL = scenario_dict(
    duration=2.0,
    controller={"rate_hz": 100, "robust": {"enabled": True}},
    robot={"speed": 0.5, "wheel_speed_limit": 0.814},
    sensors={"position_noise_std": 0.002, "heading_noise_std_deg": 0.5},
)


def scalar_contained(scenario, x, y, heading_rad, seed=None) -> bool:
    """Whether the scalar loop of ``run`` keeps this start inside the fence (no pre-alignment);
    ``seed``: the sensor's seed (default the scenario's)."""
    from dataclasses import replace

    from geofence_mujoco.config.schema import StartSpec

    start = StartSpec(x=float(x), y=float(y), heading_deg=float(np.degrees(heading_rad)))
    scenario = replace(scenario, robot=replace(scenario.robot, start=start))
    if seed is not None:
        scenario = replace(scenario, sensors=replace(scenario.sensors, seed=int(seed)))
    law = make_law(scenario, robust_setup(scenario))
    loop = build_loop(scenario, make_plant(scenario), law=law, prealign=False).run()
    return bool(np.all(derive_columns(scenario, law, loop)["fence_margin_m"] > 0.0))


@pytest.fixture(scope="module")
def small_map(tmp_path_factory):
    folder = tmp_path_factory.mktemp("map")
    (folder / "s.yaml").write_text(json.dumps(SMALL), encoding="utf-8")
    out = folder / "out"
    args = ["map", str(folder / "s.yaml"), "--resolution", "9", "--headings", "6", "--seeds", "2"]
    code = cli_main([*args, "--out", str(out), "--no-progress"])
    return code, out, np.load(out / "map.npz")


@pytest.mark.slow
def test_map_writes_its_products_into_a_marked_folder(small_map):
    code, out, data = small_map
    assert code == 0
    assert (out / "map.png").is_file() and (out / MARKER_NAME).is_file()
    report = json.loads((out / "map.json").read_text())
    assert report["runs"] == report["starts"] * 6 * 2 and report["headings"] == 6
    assert data["x"].shape == data["y"].shape == (9,)
    for name in ("feasible_window_deg", "feasible_window_paper_deg", "contained_share", "convergence_time_s"):
        assert data[name].shape == (9, 9), name
    share = data["contained_share"]
    inside = np.isfinite(share)
    assert inside.sum() == report["starts"] and not inside[0, 0]  # the square's corner is outside
    runs_per_start = 6 * 2
    counts = share[inside] * runs_per_start
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)
    assert round(counts.sum()) == report["runs_contained"]


def test_a_noisy_map_is_what_the_scalar_loop_gives_run_by_run():
    # A weak barrier and heavy noise: whether a start near the fence stays in depends on the seed.
    raw = scenario_dict(
        duration=2.0,
        controller={"rate_hz": 100, "kappa": 0.0002},
        sensors={"position_noise_std": 0.02, "heading_noise_std_deg": 3.0, "seed": 3},
    )
    scenario = parse_scenario(raw)
    plan = containment_map.plan_map(scenario, 9, 3, 4)
    contained, _, failed, aliased = containment_map.map_chunk(plan, 0, plan.n_runs)
    assert failed == aliased == 0
    share = containment_map.run_map(plan)["contained_share"]
    per_start = contained.reshape(-1, plan.headings_rad.size, plan.seeds.size)  # position-major
    iy, ix = np.nonzero(plan.inside)
    seed_matters = 0
    for pos in np.flatnonzero(~per_start.all(axis=(1, 2))):
        x, y = plan.x_m[ix[pos]], plan.y_m[iy[pos]]
        runs = [[scalar_contained(scenario, x, y, h, s) for s in plan.seeds] for h in plan.headings_rad]
        np.testing.assert_array_equal(per_start[pos], runs)
        assert share[iy[pos], ix[pos]] == np.mean(runs)
        seed_matters += any(len(set(by_seed)) > 1 for by_seed in runs)
    assert seed_matters >= 1


def test_robust_window_is_inside_the_paper_window(small_map):
    _, _, data = small_map
    robust, paper = data["feasible_window_deg"], data["feasible_window_paper_deg"]
    inside = np.isfinite(paper)
    assert np.all(robust[inside] <= paper[inside] + 1e-9)
    assert np.any(robust[inside] < paper[inside] - 1e-6)
    scenario = parse_scenario(SMALL)
    law = make_law(scenario)
    iy, ix = np.argwhere(paper > 1.0)[0]
    x, y = data["x"][ix], data["y"][iy]
    assert paper[iy, ix] == pytest.approx(np.degrees(heading_window(law, x, y, law.delta_T).width_rad))
    assert robust[iy, ix] == pytest.approx(np.degrees(heading_window(law, x, y).width_rad))


def test_contained_share_is_what_the_scalar_loop_gives():
    # A weak barrier, so that some starts near the fence leave it.
    scenario = parse_scenario(scenario_dict(duration=2.0, controller={"rate_hz": 100, "kappa": 0.0005}))
    plan = containment_map.plan_map(scenario, 13, 4, 1)
    maps = containment_map.run_map(plan)
    share = maps["contained_share"]
    checked = 0
    breached = np.argwhere(np.isfinite(share) & (share < 1.0))
    assert len(breached) >= 2
    for iy, ix in [*breached, *np.argwhere(share == 1.0)[::15]]:
        x, y = plan.x_m[ix], plan.y_m[iy]
        expected = np.mean([scalar_contained(scenario, x, y, h) for h in plan.headings_rad])
        assert share[iy, ix] == expected, (x, y)
        checked += 1
    assert checked >= 2 + 3


def _physics_map(tmp_path, duration_s: float) -> tuple[dict, list[str], object]:
    """A small physics scenario written to ``tmp_path``, the ``map`` arguments for it and its
    output folder."""
    raw = scenario_dict(
        backend="physics",
        duration=duration_s,
        controller={"rate_hz": 50},
        robot={"wheel_speed_limit": 0.814, "speed": 0.5},
    )
    (tmp_path / "p.yaml").write_text(json.dumps(raw), encoding="utf-8")
    out = tmp_path / "out"
    return (
        raw,
        ["map", str(tmp_path / "p.yaml"), "--resolution", "4", "--headings", "2", "--out", str(out)],
        out,
    )


def test_physics_scenario_maps_its_kinematic_twin_with_a_note(tmp_path, capsys):
    _, args, out = _physics_map(tmp_path, 1.0)
    assert cli_main([*args, "--kinematic"]) == 0
    assert "kinematic twin" in capsys.readouterr().err
    assert json.loads((out / "map.json").read_text())["backend"] == "kinematic"


def test_a_physics_map_runs_the_mujoco_robot_and_agrees_with_run(tmp_path, capsys):
    """Without --kinematic a physics scenario is mapped on the MuJoCo robot (batched), and each
    start's contained share is the one the scalar physics loop of ``run`` gives for it."""
    raw, args, out = _physics_map(tmp_path, 1.5)
    assert cli_main(args) in (0, 1)
    assert "kinematic twin" not in capsys.readouterr().err
    assert json.loads((out / "map.json").read_text())["backend"] == "physics"
    share = np.load(out / "map.npz")["contained_share"]
    scenario = parse_scenario(raw)
    plan = containment_map.plan_map(scenario, 4, 2, 1)
    for iy, ix in zip(*np.nonzero(plan.inside), strict=True):
        outcomes = [scalar_contained(scenario, plan.x_m[ix], plan.y_m[iy], h) for h in plan.headings_rad]
        assert share[iy, ix] == np.mean(outcomes), (iy, ix)


def test_a_folder_the_tool_did_not_create_is_never_written(tmp_path, capsys):
    (tmp_path / "s.yaml").write_text(json.dumps(SMALL), encoding="utf-8")
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep", encoding="utf-8")
    assert cli_main(["map", str(tmp_path / "s.yaml"), "--resolution", "4", "--out", str(mine)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--out" in err
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt"]


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--resolution", "1"], "--resolution"),
        (["--headings", "0"], "--headings"),
        (["--seeds", "-2"], "--seeds"),
    ],
)
def test_bad_counts_exit_2_with_one_line(tmp_path, capsys, args, expected):
    (tmp_path / "s.yaml").write_text(json.dumps(SMALL), encoding="utf-8")
    out = tmp_path / "out"
    assert cli_main(["map", str(tmp_path / "s.yaml"), "--out", str(out), *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expected in err
    assert not out.exists()


@pytest.mark.slow
def test_map_chunks_on_a_dask_cluster_give_the_same_maps(monkeypatch):
    distributed = pytest.importorskip("distributed")
    from geofence_mujoco.sweep import batch

    monkeypatch.setattr(batch, "CHUNK_RUNS", 16)
    scenario = parse_scenario(scenario_dict(duration=1.0, controller={"rate_hz": 100, "kappa": 0.0005}))
    plan = containment_map.plan_map(scenario, 9, 3, 1)
    here = containment_map.run_map(plan)
    with (
        distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        there = containment_map.run_map(plan, client=client)
    for name in ("contained_share", "convergence_time_s"):
        np.testing.assert_array_equal(here[name], there[name])
    assert plan.n_runs > 3 * 16  # several chunks


@pytest.mark.parametrize(
    ("extra", "message"),
    [(["--resolution", "2"], "--resolution = 2"), (["--set", "controller.law=baseline"], "controller.law")],
)
def test_a_map_that_cannot_run_is_one_line_naming_the_field(tmp_path, capsys, extra, message):
    code = cli_main(
        ["map", str(REPO / "scenarios" / "khepera_experiment.yaml"), "--out", str(tmp_path / "m"), *extra]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and message in err[0] and "executor" not in err[0]
    assert not (tmp_path / "m").exists()
