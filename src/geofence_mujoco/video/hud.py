"""Heads-up display and transformed-plane inset, drawn on rendered frames with OpenCV.

Pure numpy and OpenCV: no MuJoCo, so the HUD text can be checked against ``log.csv``
without rendering. Every number the HUD prints comes from the run's log columns at the
frame's row (:func:`hud_lines`); nothing is recomputed from the rendered state.

Frames are RGB ``uint8`` arrays (height x width x 3); colours below are RGB too.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import cv2
import numpy as np

from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.loop.closed_loop import PHASE_LAW

REFERENCE_HEIGHT_PX = 720
"""Frame height [px] at which the sizes below apply; they scale linearly with the height."""

FONT = cv2.FONT_HERSHEY_SIMPLEX
FONT_SCALE = 0.6
"""OpenCV font scale at ``REFERENCE_HEIGHT_PX`` [-]."""
LINE_HEIGHT_PX = 26
"""Baseline-to-baseline distance of HUD lines at ``REFERENCE_HEIGHT_PX`` [px]."""
MARGIN_PX = 12
"""Gap between a panel and the frame edge, and a panel's inner padding [px]."""
PANEL_DIM = 0.45
"""Brightness factor of the scene behind a panel [-]: dark enough for white text."""

TEXT_RGB = (245, 245, 245)
WARN_RGB = (255, 70, 60)
CAUTION_RGB = (255, 190, 40)
SAT_RGB = (255, 70, 60)
BAR_RGB = (90, 170, 255)
FENCE_RGB = (217, 26, 26)
ORBIT_RGB = (26, 166, 51)
"""The arena's ``FENCE_RGBA`` and ``ORBIT_RGBA`` in 8-bit RGB (not imported: the arena module
pulls in dm_control, and this one stays light)."""
RHO_TRAIL_RGB = (25, 140, 242)
ROBOT_RGB = (255, 200, 15)

FENCE_WARN_MIN_M = 0.05
"""Fence margin below which the HUD shows it in the warning colour, at least [m]."""
FENCE_WARN_FRACTION = 0.10
"""... or below this fraction of the run's initial fence margin, if that is larger [-]."""
FENCE_CAUTION_FACTOR = 2.0
"""Margins under this multiple of the warning threshold show in the caution colour [-]."""

INSET_FRACTION = 0.34
"""Side of the square transformed-plane inset as a fraction of the frame height [-]."""
INSET_VIEW_MARGIN = 1.12
"""Half-extent of the inset's w-plane view as a multiple of the largest radius drawn [-]."""
ROBOT_MARKER_FRACTION = 0.07
"""Length of the virtual robot's arrow as a fraction of the inset side [-]."""

INSET_FONT_FRACTION = 0.7
"""Inset label font size relative to the HUD's [-]."""
INSET_LABEL = "transformed plane w"

WHEEL_BAR_WIDTH_PX = 150
"""Length of a full-scale wheel-speed bar at ``REFERENCE_HEIGHT_PX`` [px]."""


class HudValues(NamedTuple):
    """The logged quantities the HUD shows for one frame (one ``log.csv`` row).

    Attributes:
        t_s: Simulated time [s].
        orbit_error_m: Signed distance to the desired orbit, positive outside [m].
        fence_margin_m: Distance from the robot centre to the fence, positive inside [m].
        omega_radps: Commanded turn rate [rad/s].
        v_left_mps: Commanded left wheel speed [m/s].
        v_right_mps: Commanded right wheel speed [m/s].
        saturated: A wheel command hit the speed limit at this step.
        prealign: The step belongs to the turn-in-place pre-alignment, not the law.
    """

    t_s: float
    orbit_error_m: float
    fence_margin_m: float
    omega_radps: float
    v_left_mps: float
    v_right_mps: float
    saturated: bool
    prealign: bool


HUD_COLUMNS = (
    "t",
    "phase",
    "orbit_error_m",
    "fence_margin_m",
    "omega_cmd",
    "v_left_mps",
    "v_right_mps",
    "saturated",
)
"""Log columns the HUD reads."""


def hud_values(cols: dict[str, np.ndarray], row: int) -> HudValues:
    """The HUD quantities at log row ``row`` of the columns ``cols``."""
    return HudValues(
        t_s=float(cols["t"][row]),
        orbit_error_m=float(cols["orbit_error_m"][row]),
        fence_margin_m=float(cols["fence_margin_m"][row]),
        omega_radps=float(cols["omega_cmd"][row]),
        v_left_mps=float(cols["v_left_mps"][row]),
        v_right_mps=float(cols["v_right_mps"][row]),
        saturated=bool(cols["saturated"][row]),
        prealign=int(cols["phase"][row]) != PHASE_LAW,
    )


def hud_title(scenario: Scenario) -> str:
    """First HUD line: the scenario name, and the law when it is not the Möbius one."""
    law = scenario.controller.law
    return scenario.name if law == "mobius" else f"{scenario.name} ({law} law)"


def format_hud(title: str, values: HudValues) -> list[str]:
    """The HUD text of one frame, one string per line (``title`` first)."""
    phase = "  [pre-align]" if values.prealign else ""
    return [
        title + phase,
        f"t = {values.t_s:.2f} s",
        f"orbit error = {values.orbit_error_m:+.4f} m",
        f"fence margin = {values.fence_margin_m:.4f} m",
        f"omega = {values.omega_radps:+.3f} rad/s",
        f"wheels L {values.v_left_mps:+.3f} R {values.v_right_mps:+.3f} m/s"
        + ("  SAT" if values.saturated else ""),
    ]


def hud_lines(cols: dict[str, np.ndarray], row: int, scenario: Scenario) -> list[str]:
    """The HUD text for log row ``row``: what a frame showing that row prints.

    Args:
        cols: The run's log columns (``runlog.CSV_COLUMNS``), or any mapping with the
            :data:`HUD_COLUMNS`.
        row: Log row (control step) of the frame.
        scenario: The run's scenario (for its name).

    Returns:
        Lines: :func:`hud_title`, time [s], orbit error [m], fence margin [m], omega [rad/s],
        both wheel speeds [m/s] with ``SAT`` when the command saturated.
    """
    return format_hud(hud_title(scenario), hud_values(cols, row))


def fence_warn_threshold_m(initial_margin_m: float) -> float:
    """Fence margin under which the HUD warns [m]: the larger of 5 cm and 10 % of the start's."""
    return max(FENCE_WARN_MIN_M, FENCE_WARN_FRACTION * max(initial_margin_m, 0.0))


def _scale(height_px: int) -> float:
    return height_px / REFERENCE_HEIGHT_PX


def _dim(frame: np.ndarray, x0: int, y0: int, x1: int, y1: int) -> None:
    roi = frame[max(y0, 0) : max(y1, 0), max(x0, 0) : max(x1, 0)]
    if roi.size:
        cv2.convertScaleAbs(roi, dst=roi, alpha=PANEL_DIM)


class HudPainter:
    """Draws the HUD panel (top left) of one video.

    Args:
        height_px: Frame height [px]; sizes scale with it.
        fence_warn_m: Fence margin under which it is drawn in the warning colour [m].
        wheel_limit_mps: Per-wheel speed limit [m/s] (full scale of the wheel bars);
            infinite for an unlimited robot, then the bars use ``wheel_scale_mps``.
        wheel_scale_mps: Full scale of the wheel bars when the limit is infinite [m/s].
        origin_x_px: Left edge of the view the panel sits in [px].
    """

    def __init__(
        self,
        height_px: int,
        fence_warn_m: float,
        wheel_limit_mps: float,
        wheel_scale_mps: float,
        origin_x_px: int = 0,
    ) -> None:
        s = _scale(height_px)
        self._x0 = origin_x_px
        self._font_scale = FONT_SCALE * s
        self._thickness = max(1, round(1.6 * s))
        self._line_px = max(10, round(LINE_HEIGHT_PX * s))
        self._margin_px = max(4, round(MARGIN_PX * s))
        self._bar_px = max(20, round(WHEEL_BAR_WIDTH_PX * s))
        self._fence_warn_m = fence_warn_m
        limited = math.isfinite(wheel_limit_mps)
        self._wheel_full_mps = wheel_limit_mps if limited else max(wheel_scale_mps, 1e-9)
        self._limited = limited

    def _text_width(self, text: str) -> int:
        (w, _), _ = cv2.getTextSize(text, FONT, self._font_scale, self._thickness)
        return w

    def draw(self, frame: np.ndarray, lines: list[str], values: HudValues) -> None:
        """Draw ``lines`` (from :func:`format_hud`) with colours and wheel bars from ``values``."""
        m, lh, x0 = self._margin_px, self._line_px, self._x0
        bar_rows = 2
        width = max(self._text_width(line) for line in lines) + 2 * m
        width = max(width, self._bar_px + 2 * m + self._text_width("R "))
        height = lh * (len(lines) + bar_rows) + m
        _dim(frame, x0 + m, m, x0 + m + width, m + height)
        colours = [TEXT_RGB] * len(lines)
        margin = values.fence_margin_m
        if margin < self._fence_warn_m:
            colours[3] = WARN_RGB
        elif margin < FENCE_CAUTION_FACTOR * self._fence_warn_m:
            colours[3] = CAUTION_RGB
        if values.saturated:
            colours[5] = SAT_RGB
        x = x0 + 2 * m
        for k, (line, colour) in enumerate(zip(lines, colours, strict=True)):
            y = m + lh * (k + 1)
            thick = self._thickness + (1 if k == 0 else 0)
            cv2.putText(frame, line, (x, y), FONT, self._font_scale, colour, thick, cv2.LINE_AA)
        y = m + lh * len(lines) + lh // 3
        for label, speed in (("L", values.v_left_mps), ("R", values.v_right_mps)):
            self._wheel_bar(frame, x, y, label, speed, values.saturated)
            y += lh

    def _wheel_bar(self, frame: np.ndarray, x: int, y: int, label: str, speed: float, sat: bool) -> None:
        lh = self._line_px
        cv2.putText(
            frame, label, (x, y + lh // 2), FONT, self._font_scale, TEXT_RGB, self._thickness, cv2.LINE_AA
        )
        x0 = x + self._text_width("R ")
        half = self._bar_px // 2
        mid = x0 + half
        top, bottom = y + lh // 6, y + lh // 2
        cv2.rectangle(frame, (x0, top), (x0 + self._bar_px, bottom), (110, 110, 110), 1)
        fraction = max(-1.0, min(1.0, speed / self._wheel_full_mps))
        end = mid + round(fraction * half)
        at_limit = self._limited and abs(fraction) >= 1.0 - 1e-9
        colour = SAT_RGB if (sat and at_limit) else BAR_RGB
        cv2.rectangle(frame, (min(mid, end), top + 1), (max(mid, end), bottom - 1), colour, -1)
        cv2.line(frame, (mid, top - 2), (mid, bottom + 2), TEXT_RGB, 1)


class TransformedInset:
    """The transformed (w) plane as a square inset: both circle images, rho trail, virtual robot.

    In the transformed plane the orbit and the fence become the concentric circles
    |w| = |alpha| and |w| = fence image radius; the controller keeps the virtual robot (at
    rho, heading gamma) inside the annulus between them. No other view shows this.

    Args:
        height_px: Frame height [px]; the inset side is ``INSET_FRACTION`` of it.
        orbit_image_radius: |alpha| [-].
        fence_image_radius: Radius of the fence's image [-].
        rho_max: Largest |rho| of the run [-], so the whole trail fits.
    """

    def __init__(
        self, height_px: int, orbit_image_radius: float, fence_image_radius: float, rho_max: float
    ) -> None:
        s = _scale(height_px)
        self.side_px = 2 * round(INSET_FRACTION * height_px / 2)
        self._margin_px = max(4, round(MARGIN_PX * s))
        self._font_scale = INSET_FONT_FRACTION * FONT_SCALE * s
        self._thickness = max(1, round(1.2 * s))
        extent = INSET_VIEW_MARGIN * max(orbit_image_radius, fence_image_radius, rho_max, 1e-9)
        self._px_per_unit = (self.side_px / 2) / extent
        self._r_orbit = orbit_image_radius
        self._r_fence = fence_image_radius
        self._arrow_px = max(6, round(ROBOT_MARKER_FRACTION * self.side_px))

    def _to_px(self, x0: int, y0: int, w: np.ndarray) -> np.ndarray:
        c = self.side_px / 2
        px = np.empty((len(w), 2), np.int32)
        px[:, 0] = np.rint(x0 + c + w[:, 0] * self._px_per_unit)
        px[:, 1] = np.rint(y0 + c - w[:, 1] * self._px_per_unit)
        return px

    def draw(
        self, frame: np.ndarray, rho_trail: np.ndarray, rho: tuple[float, float], gamma_rad: float
    ) -> None:
        """Draw the inset in the bottom-right corner of ``frame``.

        Args:
            frame: RGB frame, drawn on in place.
            rho_trail: (n, 2) transformed positions so far, oldest first [-].
            rho: Current transformed position (x, y) [-].
            gamma_rad: Current transformed heading [rad].
        """
        h, w = frame.shape[:2]
        side, m = self.side_px, self._margin_px
        x0, y0 = w - side - m, h - side - m
        _dim(frame, x0, y0, x0 + side, y0 + side)
        (_, text_h), _ = cv2.getTextSize(INSET_LABEL, FONT, self._font_scale, self._thickness)
        cv2.putText(
            frame,
            INSET_LABEL,
            (x0 + m // 2, y0 + m // 2 + text_h),
            FONT,
            self._font_scale,
            TEXT_RGB,
            self._thickness,
            cv2.LINE_AA,
        )
        centre = (x0 + side // 2, y0 + side // 2)
        points = np.vstack([rho_trail.reshape(-1, 2), np.asarray(rho, float).reshape(1, 2)])
        points = points[np.isfinite(points).all(axis=1)]
        if len(points) >= 2:
            cv2.polylines(frame, [self._to_px(x0, y0, points)], False, RHO_TRAIL_RGB, 1, cv2.LINE_AA)
        for radius, colour in ((self._r_fence, FENCE_RGB), (self._r_orbit, ORBIT_RGB)):
            cv2.circle(
                frame, centre, max(1, round(radius * self._px_per_unit)), colour, self._thickness, cv2.LINE_AA
            )
        if not (np.isfinite(rho).all() and math.isfinite(gamma_rad)):
            return
        tip_dir = np.array([math.cos(gamma_rad), math.sin(gamma_rad)])
        side_dir = np.array([-tip_dir[1], tip_dir[0]])
        here = np.asarray(rho, float)
        unit = self._arrow_px / self._px_per_unit
        triangle = np.array(
            [
                here + unit * tip_dir,
                here - 0.5 * unit * tip_dir + 0.45 * unit * side_dir,
                here - 0.5 * unit * tip_dir - 0.45 * unit * side_dir,
            ]
        )
        cv2.fillConvexPoly(frame, self._to_px(x0, y0, triangle), ROBOT_RGB, cv2.LINE_AA)
