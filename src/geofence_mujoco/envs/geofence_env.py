"""The geofence as a Gymnasium environment: one control step of the closed loop per ``step``.

The environment is the project's closed loop with the controller replaced by the agent. It is
built from the loop's own parts: the plant of :func:`runner.make_plant`, the pose sensor of
:func:`assembly.make_sensor`, the Möbius law of :func:`assembly.make_law` (which defines E and
delta_T) and the wheels of :func:`assembly.make_drive` (the mapping and saturation with
``robot.saturation``). One ``step`` holds the action for one control period.

Once :meth:`GeofenceEnv.track_law` is called (the shield does), the environment also runs
the scenario's controller (:func:`assembly.make_controller`: the Möbius law behind the
robust layer) on every measurement from the next reset on, and tells it what was actually
sent, exactly as :class:`~geofence_mujoco.loop.closed_loop.ClosedLoop` does. It never acts unless asked:
:meth:`GeofenceEnv.law_action` is its command for the current measurement, which
:class:`~geofence_mujoco.envs.GeofenceShield` substitutes. Without it ``step`` costs less.

Observation (float32, 9 values, all from the MEASURED pose, i.e. with the sensor's noise and
latency): x [m], y [m], cos(heading), sin(heading), orbit error |r - c_d| - r_d [m], fence
margin R_f - |r - c_f| [m], Re E, Im E (E of eq. ``error_transformed_plane``, standard units)
and |E| / delta_T.

Reward: -|measured orbit error| [m] - :data:`TURN_PENALTY` (omega / omega_max)^2, with
omega the turn rate sent. ``info["cost"]`` is 1.0 for a step whose TRUE pose at its end is
outside the fence (Safety-Gymnasium's convention), else 0.0.

Episodes: the environment truncates itself after ``scenario.duration`` x
``controller.rate_hz`` steps (it is registered without a fixed ``max_episode_steps``, so that
``gymnasium.make`` keeps the scenario's length). A ``step`` before the first ``reset``, or
after a step that terminated or truncated, raises ``gymnasium.error.ResetNeeded`` before the
plant moves.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from geofence_mujoco.config.fields import reject_unknown_keys
from geofence_mujoco.config.loading import ScenarioSource, parse_scenario, scenario_from
from geofence_mujoco.config.schema import Scenario, StartSpec
from geofence_mujoco.core.control import cos_sin
from geofence_mujoco.core.feasibility import heading_window, wrap_angle
from geofence_mujoco.core.geometry import Circle
from geofence_mujoco.core.wheels import WheelCommand, body_twist, turn_rate_range_radps
from geofence_mujoco.errors import ConfigError, InfeasibleStartError
from geofence_mujoco.loop.assembly import (
    make_controller,
    make_drive,
    make_law,
    make_sensor,
    refuse_local_margin,
    robust_setup,
)
from geofence_mujoco.loop.controller import Command
from geofence_mujoco.runs.runner import make_plant

DEFAULT_SCENARIO_NAME = "gym_khepera.yaml"
"""The default scenario file (``scenarios/`` of the repository)."""

TURN_PENALTY = 0.01
"""Weight of the squared normalised turn rate in the reward [m]."""

ACTION_MODES = ("omega", "wheels")
RENDER_MODES = ("rgb_array",)

MAX_START_DRAWS = 10_000
"""Rejection-sampling attempts for a start with a non-empty feasible window [-]."""

SENSOR_SEED_BOUND = 2**63 - 1
"""Sensor seeds are drawn from [0, this) with the environment's seeded generator [-]."""

OBSERVATION_NAMES = (
    "x_m",
    "y_m",
    "cos_heading",
    "sin_heading",
    "orbit_error_m",
    "fence_margin_m",
    "E_re",
    "E_im",
    "E_over_delta_T",
)
"""The observation's components, in order (all from the measured pose)."""

RESET_OPTIONS = ("start",)
START_KEYS = ("x", "y", "heading_deg")


def default_scenario_path() -> Path:
    """``scenarios/gym_khepera.yaml`` of the repository this package sits in."""
    here = Path(__file__).resolve()
    for candidate in (here.parents[1] / "_scenarios", here.parents[3] / "scenarios"):
        path = candidate / DEFAULT_SCENARIO_NAME
        if path.is_file():
            return path
    raise FileNotFoundError(f"cannot find scenarios/{DEFAULT_SCENARIO_NAME}; pass scenario=<path>")


def resolve_scenario(scenario: ScenarioSource | None) -> Scenario:
    """A :class:`Scenario` from a path, a mapping, a scenario, or None (the default scenario).

    Raises:
        ConfigError: ``scenario`` is none of these, or not a valid scenario.
    """
    return scenario_from(default_scenario_path() if scenario is None else scenario, "scenario")


def _check_choice(name: str, value: Any, options: tuple) -> None:
    if value not in options:
        raise ConfigError(name, value, f"must be one of {list(options)}")


def _float32_at_most(value: float) -> np.float32:
    """The largest float32 not above ``value``: an action on the box's edge is not saturated."""
    rounded = np.float32(value)
    return rounded if float(rounded) <= value else np.nextafter(rounded, np.float32(0.0))


class GeofenceEnv(gym.Env):
    """The Khepera geofence as a Gymnasium environment (see the module docstring).

    Args:
        scenario: a scenario file, a scenario mapping or a :class:`Scenario` (as
            :func:`geofence_mujoco.load_scenario` takes); default ``scenarios/gym_khepera.yaml``
            (physics, Khepera experiment geometry, 2 mm / 0.5 deg noise, 100 Hz, 30 s). Its
            ``duration`` is the episode length (truncation), its ``robot.start`` is unused
            (``reset`` draws the start) and its ``sensors.seed`` is replaced by one drawn from
            the reset seed.
        render_mode: None or ``"rgb_array"`` (``video.width`` x ``video.height`` frames of the
            project's renderer: fence, orbit, trail of the true path).
        action: ``"omega"``: the turn rate [rad/s] at the constant forward speed ``robot.speed``,
            bounded by what both wheels realise at that speed, +-2 (limit - v) / d_w;
            ``"wheels"``: (left, right) wheel speeds [m/s] within +-the wheel-speed limit.
            Either goes through :func:`wheels.saturate` with ``robot.saturation``, so an
            action outside the box is saturated as a run's command would be.
        terminate_on_exit: end the episode when the true pose is outside the fence by more
            than the robot's body radius.
        hud: draw the project's HUD panel on rendered frames.

    Attributes:
        scenario: the scenario of the current episode (its start and sensor seed).
        law: the Möbius law (tightened barrier delta' with the robust layer).
        delta_T: the paper's barrier [-]; ``law.barrier_delta`` is the law's.
        wheel_separation_m: d_w of the wheel mapping [m].
        omega_max_radps: the turn-rate bound of the ``omega`` action [rad/s].
        max_episode_steps: control steps of ``scenario.duration``: the step that reaches it
            truncates.
        dt_s: control period [s]; ``latency_steps``: the sensor's latency [steps].
        fence: the geofence (the scenario's, not shrunk by ``controller.fence_margin``).
        measured_pose: (x [m], y [m], heading [rad]) of the current measurement.
        encoder_twist: (v [m/s], omega [rad/s]) the wheel encoders report now.
        sent_twist: (v, omega) of the command held over the last control period.
        sent_twists: (v, omega) of the commands held over the last ``latency_steps`` control
            periods, oldest first (what moved the robot since the current measurement's pose).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": list(RENDER_MODES), "render_fps": 30}

    def __init__(
        self,
        scenario: Scenario | str | Path | None = None,
        render_mode: str | None = None,
        *,
        action: str = "omega",
        terminate_on_exit: bool = True,
        hud: bool = True,
    ) -> None:
        super().__init__()
        _check_choice("action", action, ACTION_MODES)
        if render_mode is not None:
            _check_choice("render_mode", render_mode, RENDER_MODES)
        base = resolve_scenario(scenario)
        if base.controller.law != "mobius":
            raise ConfigError("controller.law", base.controller.law, "must be 'mobius' for the environment")
        refuse_local_margin(base, "the environment")
        self._base = self.scenario = base
        self.render_mode = render_mode
        self.action_mode = action
        self.terminate_on_exit = bool(terminate_on_exit)
        self.hud = bool(hud)
        self.metadata = {**self.metadata, "render_fps": base.video.fps}
        self.setup = robust_setup(base)
        self.law = make_law(base, self.setup)
        self.delta_T = self.law.delta_T
        robot = base.robot
        self.drive = make_drive(base)
        self.wheel_separation_m = self.drive.separation_m
        self._limit_mps = self.drive.wheel_speed_limit_mps
        self._body_radius_m = robot.dimensions.body_radius_m
        self._speed_mps = robot.speed
        self.dt_s = base.control_period_s
        self.latency_steps = base.sensors.latency_steps
        self.max_episode_steps = base.n_control_steps
        self.omega_max_radps = turn_rate_range_radps(
            self._speed_mps, self._limit_mps, self.wheel_separation_m
        )
        geo = base.geometry
        self.fence = Circle(geo.fence.center, geo.fence.radius)
        self._orbit_center = complex(*geo.orbit.center)
        self._orbit_radius_m = geo.orbit.radius
        bound = _float32_at_most(self.omega_max_radps if action == "omega" else self._limit_mps)
        bound = np.full(1 if action == "omega" else 2, bound, np.float32)
        self.action_space = gym.spaces.Box(-bound, bound, dtype=np.float32)
        inf = np.inf
        low = np.array([-inf, -inf, -1.0, -1.0, -inf, -inf, -inf, -inf, 0.0], np.float32)
        high = np.array([inf, inf, 1.0, 1.0, inf, inf, inf, inf, inf], np.float32)
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float32)
        self._plant = None
        self._episode_over = True
        self._controller = None
        self._tracking = False
        self._renderer = None
        self._trail: list[tuple[float, float]] = []

    # --- episode ------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode: draw (or take from ``options["start"]``) a start, rebuild the loop.

        The start is drawn uniformly over the fence's disc (rejecting positions with no
        feasible heading) with its heading uniform over the feasible window of the law
        (:func:`feasibility.heading_window`, |E| < delta'). ``options={"start": {"x": ..,
        "y": .., "heading_deg": ..}}`` fixes it instead (validated like ``robot.start``).
        The sensor noise seed is drawn from the same generator, so a reset seed fixes the
        whole episode.
        """
        super().reset(seed=seed)
        options = {} if options is None else options
        if not isinstance(options, dict):
            raise ConfigError("options", options, f"must be a mapping with keys from {list(RESET_OPTIONS)}")
        reject_unknown_keys(options, RESET_OPTIONS, "options")
        sensor_seed = int(self.np_random.integers(SENSOR_SEED_BOUND))
        start = self._given_start(options["start"]) if "start" in options else self._draw_start()
        base = self._base
        self.scenario = dataclasses.replace(
            base,
            robot=dataclasses.replace(base.robot, start=start),
            sensors=dataclasses.replace(base.sensors, seed=sensor_seed),
        )
        self._plant = make_plant(self.scenario)
        self._sensor = make_sensor(self.scenario, self.max_episode_steps + 1)
        self._controller = make_controller(self.scenario, self.law, self.setup) if self._tracking else None
        self._steps = 0
        self._episode_over = False
        self._twist = (self._speed_mps if self.scenario.physics.start_at_speed else 0.0, 0.0)
        self._sent_twists = deque([self._twist] * self.latency_steps, maxlen=self.latency_steps)
        pose = self._plant.pose()
        self._trail = [pose[:2]]
        self._last_command = WheelCommand(0.0, 0.0, False)
        self._measure(pose)
        return self._observation(), self._info(*pose, saturated=False)

    def _given_start(self, value: Any) -> StartSpec:
        """``options["start"]`` validated like a scenario's ``robot.start``."""
        if not isinstance(value, dict):
            raise ConfigError("options.start", value, f"must be a mapping with keys {list(START_KEYS)}")
        reject_unknown_keys(value, START_KEYS, "options.start")
        data = self._base.to_dict()
        data["robot"]["start"] = dict(value)
        try:
            return parse_scenario(data).robot.start
        except ConfigError as err:
            raise ConfigError(
                err.field.replace("robot.start", "options.start", 1), err.value, err.allowed
            ) from None

    def _draw_start(self) -> StartSpec:
        """A start uniform over the fence's disc with a heading uniform in its feasible window."""
        rng = self.np_random
        fence = self.fence
        for _ in range(MAX_START_DRAWS):
            radius = fence.radius_m * math.sqrt(rng.random())
            angle = 2.0 * math.pi * rng.random()
            x = fence.center_xy_m[0] + radius * math.cos(angle)
            y = fence.center_xy_m[1] + radius * math.sin(angle)
            if not fence.margin(complex(x, y)) > 0.0:
                continue
            try:
                window = heading_window(self.law, x, y)
            except InfeasibleStartError:
                continue
            if window.width_rad <= 0.0:
                continue
            heading = window.best_heading_rad + window.width_rad * (rng.random() - 0.5)
            return StartSpec(x=x, y=y, heading_deg=math.degrees(wrap_angle(heading)))
        raise InfeasibleStartError(f"no feasible start found in {MAX_START_DRAWS} draws inside the fence")

    def _action_values(self, action: Any) -> list[float] | None:
        """The action's numbers, or None if it is not of the action box's shape (a bare number
        stands for a one-element box; None is no action)."""
        if action is None:
            return None
        try:
            array = np.asarray(action, dtype=float)
        except (TypeError, ValueError):
            return None
        shape = self.action_space.shape
        if array.shape != shape and not (array.shape == () and shape == (1,)):
            return None
        return array.ravel().tolist()

    def is_nonfinite_action(self, action: Any) -> bool:
        """Whether ``action`` has the action box's size but a NaN or infinite value in it."""
        values = self._action_values(action)
        return values is not None and not all(map(math.isfinite, values))

    def command_for(self, action: Any) -> WheelCommand:
        """The wheel command an action becomes: the run's mapping and saturation."""
        values = self._action_values(action)
        if values is None or not all(map(math.isfinite, values)):
            raise ConfigError(
                "action",
                action,
                f"must be {self.action_space.shape[0]} finite number(s) ({self.action_mode} mode)",
            )
        if self.action_mode == "omega":
            speed, omega = self._speed_mps, values[0]
        else:
            speed, omega = body_twist(values[0], values[1], self.wheel_separation_m)
        return self.drive.command(speed, omega)

    def twist_of(self, command: WheelCommand) -> tuple[float, float]:
        """(v [m/s], omega [rad/s]) that a wheel command realises (:func:`wheels.body_twist`)."""
        return self.drive.twist(command)

    def check_steppable(self) -> None:
        """Refuse a step before the first ``reset`` or after the episode ended.

        Raises:
            gymnasium.error.ResetNeeded: no episode is running; nothing was changed.
        """
        if self._plant is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        if self._episode_over:
            raise gym.error.ResetNeeded("the episode has ended (terminated or truncated); call reset()")

    def step(self, action):
        """Hold ``action`` for one control period; observe the next measurement.

        Raises:
            gymnasium.error.ResetNeeded: before ``reset`` or after the episode ended.
            ConfigError: an action that is not the action box's size of finite numbers.
        """
        self.check_steppable()
        command = self.command_for(action)
        self.record_sent(command)
        self._plant.apply(command)
        self._plant.advance(self.dt_s)
        return self.finish_step(command)

    def record_sent(self, command: WheelCommand) -> None:
        """Note ``command`` as the one held over the coming control period and tell the
        controller (the first half of ``step``; the plant is not moved here)."""
        self._twist = self.twist_of(command)
        self._sent_twists.append(self._twist)
        if self._controller is not None:
            self._controller.sent(command)
        self._last_command = command

    def finish_step(self, command: WheelCommand):
        """The step's result once the plant has held ``command`` for one control period: the
        measurement, observation, reward, termination, truncation and ``info`` (the second
        half of ``step``; :class:`~geofence_mujoco.envs.GeofenceVectorEnv` moves the plants of
        all its environments in between and computes the same result for all of them at once
        with :meth:`observations` and :meth:`step_infos`)."""
        x, y, heading = self.observe_step()
        info = self._info(x, y, heading, saturated=command.saturated)
        terminated = bool(self.exited(info["fence_margin_m"]))
        truncated = self.steps >= self.max_episode_steps
        self.end_step(terminated or truncated)
        obs = self._observation()
        reward = self.reward(float(obs[4]), self._twist[1])
        return obs, reward, terminated, truncated, info

    def observe_step(self) -> tuple[float, float, float]:
        """Count the step the plant has just made, take its true pose and measure it (the
        tracked controller evaluated on the measurement); return the true pose."""
        self._steps += 1
        pose = self._plant.pose()
        self._trail.append(pose[:2])
        self._measure(pose)
        return pose

    def end_step(self, over: bool) -> None:
        """Note whether the step just observed ended the episode (terminated or truncated)."""
        self._episode_over = bool(over)

    @property
    def steps(self) -> int:
        """Control steps of the current episode so far."""
        return self._steps

    def exited(self, fence_margin_m):
        """Whether a true fence margin (a number or an array) ends the episode: with
        ``terminate_on_exit``, the robot's body is wholly outside the fence."""
        return (fence_margin_m < -self._body_radius_m) & self.terminate_on_exit

    def reward(self, orbit_error_m, omega_radps):
        """-|orbit error| - :data:`TURN_PENALTY` (omega / omega_max)^2, of numbers or arrays."""
        turn = omega_radps / self.omega_max_radps
        return -abs(orbit_error_m) - TURN_PENALTY * (turn * turn)

    @property
    def plant(self):
        """The plant of the current episode (None before the first ``reset``)."""
        return self._plant

    def use_plant(self, plant) -> None:
        """Go on with ``plant`` in place of the episode's plant: one in the same state, such as
        :class:`~geofence_mujoco.envs.GeofenceVectorEnv`'s view of its batch row (it needs
        ``pose()`` and ``wheel_speeds()``)."""
        self._plant = plant

    def _measure(self, pose: tuple[float, float, float]) -> None:
        """Measure the true ``pose`` of this step and evaluate the tracked controller on it."""
        x, y, heading = pose
        self.measured_pose = self._sensor.measure(self._steps, x, y, wrap_angle(heading))
        encoder_speeds = self._plant.wheel_speeds()
        self.encoder_twist = body_twist(*encoder_speeds, self.wheel_separation_m)
        if self._controller is not None:
            self._law_command = self._controller.command(self.measured_pose, encoder_speeds)

    def _observation(self) -> np.ndarray:
        """The observation of the current measurement (its array form: :meth:`observations`;
        change both together)."""
        xm, ym, hm = self.measured_pose
        error = complex(self.law.transformed_state(xm, ym, hm).error)
        return np.array(
            [
                xm,
                ym,
                math.cos(hm),
                math.sin(hm),
                self._orbit_error(xm, ym),
                float(self.fence.margin(complex(xm, ym))),
                error.real,
                error.imag,
                abs(error) / self.delta_T,
            ],
            dtype=np.float32,
        )

    def observations(
        self, x_m: np.ndarray, y_m: np.ndarray, heading_rad: np.ndarray, error: np.ndarray | None = None
    ) -> np.ndarray:
        """:meth:`_observation` of many measured poses at once, one row each, bit for bit
        (``test_the_array_forms_equal_the_scalar_ones_on_general_geometry``).

        ``error``: E of the poses, when the caller has it (``law.transformed_state``).
        """
        if error is None:
            error = self.law.transformed_state(x_m, y_m, heading_rad).error
        e_re, e_im = error.real, error.imag
        cos, sin = cos_sin(heading_rad)
        columns = (
            x_m,
            y_m,
            cos,
            sin,
            np.hypot(x_m - self._orbit_center.real, y_m - self._orbit_center.imag) - self._orbit_radius_m,
            self.fence.margin(x_m + 1j * y_m),
            e_re,
            e_im,
            np.hypot(e_re, e_im) / self.delta_T,
        )
        return np.stack(columns, axis=1).astype(np.float32)

    def _info(self, x: float, y: float, heading: float, *, saturated: bool) -> dict[str, Any]:
        """The step's ``info`` at the true pose (its array form: :meth:`step_infos`; change both
        together)."""
        margin = float(self.fence.margin(complex(x, y)))
        error = complex(self.law.transformed_state(x, y, heading).error)
        return {
            "cost": 1.0 - (margin > 0.0),
            "fence_margin_m": margin,
            "E_over_delta_T": abs(error) / self.delta_T,
            "saturated": bool(saturated),
            "t_s": self._steps * self.dt_s,
        }

    def step_infos(
        self,
        x_m: np.ndarray,
        y_m: np.ndarray,
        heading_rad: np.ndarray,
        saturated: np.ndarray,
        steps: np.ndarray,
        error: np.ndarray | None = None,
    ) -> dict[str, np.ndarray]:
        """:meth:`_info` of many true poses at once, as arrays by key, bit for bit (``error``
        as in :meth:`observations`)."""
        margin = self.fence.margin(x_m + 1j * y_m)
        if error is None:
            error = self.law.transformed_state(x_m, y_m, heading_rad).error
        return {
            "cost": 1.0 - (margin > 0.0),
            "fence_margin_m": margin,
            "E_over_delta_T": np.hypot(error.real, error.imag) / self.delta_T,
            "saturated": np.asarray(saturated, dtype=bool),
            "t_s": steps * self.dt_s,
        }

    # --- what the shield reads ------------------------------------------------------------

    @property
    def sent_twist(self) -> tuple[float, float]:
        """(v [m/s], omega [rad/s]) of the command held over the last control period."""
        return self._twist

    @property
    def sent_twists(self) -> tuple[tuple[float, float], ...]:
        """(v [m/s], omega [rad/s]) of the commands held over the last ``latency_steps``
        control periods, oldest first (those before the episode: its start twist)."""
        return tuple(self._sent_twists)

    def track_law(self) -> None:
        """Run the scenario's controller alongside the agent from the next reset on."""
        self._tracking = True

    def law_action(self) -> np.ndarray:
        """The scenario's controller's command for the current measurement, as an action.

        ``omega`` mode: the law's turn rate (possibly beyond the box; saturated like a run's
        command). ``wheels`` mode: the saturated wheel speeds of the controller's forward
        speed (the robust layer's ramp) and turn rate.

        Raises:
            gymnasium.error.ResetNeeded: the controller is not tracked in this episode (call
                :meth:`track_law`, then ``reset``).
        """
        if self._controller is None:
            raise gym.error.ResetNeeded("law_action() needs track_law() before reset()")
        return self.action_of(self._law_command)

    def action_of(self, command: Command) -> np.ndarray:
        """A controller's command as an action of this environment's mode: the turn rate it
        asked for (``omega``), or its saturated wheel speeds (``wheels``)."""
        if self.action_mode == "omega":
            return np.array([command.omega_radps], np.float32)
        return np.array([command.wheels.v_left_mps, command.wheels.v_right_mps], np.float32)

    # --- rendering ----------------------------------------------------------------------

    def render(self):
        """The current frame (``rgb_array``): the arena from above with the true path."""
        if self.render_mode is None or self._plant is None:
            return None
        if self._renderer is None:
            from geofence_mujoco.envs.render import EnvRenderer

            self._renderer = EnvRenderer(self._base, hud=self.hud)
        x, y, _ = self._plant.pose()
        return self._renderer.frame(
            self._plant,
            self._trail,
            self._steps * self.dt_s,
            self._last_command,
            self._twist[1],
            self._orbit_error(x, y),
            float(self.fence.margin(complex(x, y))),
        )

    def _orbit_error(self, x: float, y: float) -> float:
        return abs(complex(x, y) - self._orbit_center) - self._orbit_radius_m

    def close(self) -> None:
        """Free the renderer's GL context."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
