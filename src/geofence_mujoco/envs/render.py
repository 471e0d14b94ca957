"""``rgb_array`` frames of the environment: the project's renderer with a trail that grows.

:class:`~geofence_mujoco.video.render.SceneRenderer` draws a run's path; an episode's path
grows step by step, so :class:`EnvRenderer` hands it the path so far
(:meth:`~geofence_mujoco.video.render.SceneRenderer.set_trail`) before each frame. The HUD is
the videos' panel (:mod:`geofence_mujoco.video.hud`).
"""

from __future__ import annotations

import numpy as np

from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.core.wheels import WheelCommand
from geofence_mujoco.video.hud import HudPainter, HudValues, fence_warn_threshold_m, format_hud, hud_title
from geofence_mujoco.video.render import SceneRenderer


class EnvRenderer:
    """Renders the environment's frames (one per :meth:`frame` call).

    Args:
        scenario: the environment's scenario (arena, ``video`` size and quality).
        hud: draw the HUD panel.
    """

    def __init__(self, scenario: Scenario, *, hud: bool) -> None:
        self._scenario = scenario
        self._scene = SceneRenderer(scenario, np.zeros((1, 2)))
        self._out = np.zeros((self._scene.height, self._scene.width, 3), np.uint8)
        limit = scenario.robot.dimensions.wheel_speed_limit_mps
        self._painter = (
            HudPainter(self._scene.height, fence_warn_threshold_m(0.0), limit, 2.0 * scenario.robot.speed)
            if hud
            else None
        )
        self._title = hud_title(scenario)

    def frame(
        self,
        plant,
        trail: list[tuple[float, float]],
        t_s: float,
        command: WheelCommand,
        omega_radps: float,
        orbit_error_m: float,
        fence_margin_m: float,
    ) -> np.ndarray:
        """The frame of the plant's current state, with the true path ``trail`` [m]."""
        scene = self._scene
        if hasattr(plant, "qpos"):
            scene.set_qpos(plant.qpos())
        else:
            scene.set_pose(*plant.pose())
        scene.set_trail(np.asarray(trail, float))
        scene.render(len(trail), trail[-1], self._out)
        image = self._out.copy()
        if self._painter is not None:
            values = HudValues(
                t_s,
                orbit_error_m,
                fence_margin_m,
                omega_radps,
                command.v_left_mps,
                command.v_right_mps,
                command.saturated,
                False,
            )
            self._painter.draw(image, format_hud(self._title, values), values)
        return image

    def close(self) -> None:
        """Free the GL context."""
        self._scene.close()
