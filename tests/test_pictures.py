"""The pictures a user looks at first say what they show, and hide nothing they should show."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pytest
from matplotlib.figure import Figure

from conftest import scenario_dict
from geofence_mujoco.config.loading import parse_scenario
from geofence_mujoco.runs import plots
from geofence_mujoco.runs.runner import simulate
from geofence_mujoco.sweep import containment_map
from geofence_mujoco.sweep.plots import start_map_title


@pytest.fixture(scope="module")
def sim():
    return simulate(parse_scenario(scenario_dict(duration=8.0, robot={"wheel_speed_limit": 1.5})))


def _line(ax, label: str):
    return next(line for line in ax.get_lines() if line.get_label() == label)


def test_the_orbit_is_drawn_over_a_thin_translucent_path(sim):
    fig = plots.trajectory_figure(sim.scenario, sim.law, sim.cols)
    ax = fig.axes[0]
    orbit, path = _line(ax, "desired orbit C"), _line(ax, "robot (true)")
    assert orbit.get_zorder() > path.get_zorder()
    assert path.get_alpha() < 1.0 and path.get_linewidth() < orbit.get_linewidth()
    plt.close(fig)


def test_the_wheel_limit_lines_are_in_the_legend(sim):
    fig = plots.commands_figure(sim.scenario, sim.cols)
    labels = [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
    assert labels == ["left", "right", "wheel-speed limit ±1.5 m/s"]
    plt.close(fig)


def test_every_run_picture_is_written(sim, tmp_path):
    written = plots.plot_run(sim.scenario, sim.law, sim.cols, tmp_path)
    assert [p.name for p in written] == ["trajectory.png", "transformed.png", "errors.png", "commands.png"]
    assert all(p.stat().st_size > 10_000 for p in written)


def test_the_map_legend_covers_no_panel(monkeypatch, tmp_path):
    saved = []
    monkeypatch.setattr(Figure, "savefig", lambda fig, *a, **k: saved.append(fig))
    monkeypatch.setattr(plt, "close", lambda fig=None: None)
    plan = containment_map.plan_map(parse_scenario(scenario_dict(duration=1.0)), 7, 2, 1)
    maps = containment_map.run_map(plan)
    robust, paper = containment_map.window_maps(plan)
    containment_map._plot(plan, maps, robust, paper, tmp_path / "map.png")
    (fig,) = saved
    assert all(ax.get_legend() is None for ax in fig.axes)
    (legend,) = fig.legends
    renderer = fig.canvas.get_renderer()
    box = legend.get_window_extent(renderer)
    assert not any(box.overlaps(ax.get_window_extent(renderer)) for ax in fig.axes)
    plt.close(fig)


def test_a_paired_start_map_says_its_starts_repeat():
    rows = [{"robot.start.x": float(i % 3), "robot.start.y": 0.0} for i in range(72)]
    title = start_map_title(True, rows)
    assert "72 runs from 3 distinct starts" in title and "paired" in title
    unpaired = [{"robot.start.x": float(i), "robot.start.y": 0.0} for i in range(5)]
    assert start_map_title(False, unpaired) == "start positions by outcome: 5 runs from 5 distinct starts"
