"""The Möbius shield: any policy's action, unless it would carry |E| towards the barrier.

Containment follows from |E| < delta_T (the paper's theorem), and the scenario's controller
(the Möbius law behind the robust layer) keeps |E| below its tightened barrier delta' once it
drives. Before each step the shield predicts where the policy's proposal would take |E| / delta'
(one-step prediction, below) and substitutes the controller's command
(:meth:`GeofenceEnv.law_action`) when the prediction ends

* below ``engage`` (``release`` while the shield is engaged: hysteresis against chatter):
  never, the proposal passes;
* between that and ``ceiling``: if it ends more than :data:`LAW_TOLERANCE` above where the
  controller's own command would end (a proposal no worse than the law's passes);
* at or above ``ceiling`` (the state nears the barrier): unless the proposal sends the
  controller's command itself (turn rate and speed within :data:`SAME_TURN_RATE_RADPS` and
  :data:`SAME_SPEED_MPS`), so that the Möbius policy is left alone.

The prediction starts from the measured pose, carries it over the sensor latency along the
commands sent since (:func:`~geofence_mujoco.loop.kinematic.carry_over_latency`, the robust
layer's own latency prediction), then over ``lookahead_steps`` control periods along the
candidate's command, with the turn rate moving from the encoders' value towards the command at
the drive's turn-acceleration limit, and then on for the plant's turn lag plus the time to
brake that turn rate to zero (:func:`assembly.scenario_plant_facts`; an ideal drive on the
kinematic backend neither ramps nor brakes). |E| depends on the heading as much as on the
position, and a spinning robot cannot stop at once: a plain arc of the command, judged by a
plain threshold, engages too late against the full-turn adversaries, which then breach the
fence.

A proposal of the right size with a NaN or infinite value in it (a policy whose numbers blew
up) is never sent: the shield sends the controller's command instead and counts the step
(``info["nonfinite_action"]``, ``info["nonfinite_actions"]`` and
:attr:`GeofenceShield.nonfinite_actions`). A proposal of the wrong size is a programming error
and raises :class:`~geofence_mujoco.errors.ConfigError`, as the environment does.
"""

from __future__ import annotations

import math

import gymnasium as gym

from geofence_mujoco.errors import ConfigError
from geofence_mujoco.loop.assembly import scenario_plant_facts
from geofence_mujoco.loop.kinematic import arc, carry_over_latency

DEFAULT_ENGAGE = 0.7
"""Predicted |E| / delta' from which the shield checks proposals [-]."""
DEFAULT_RELEASE = 0.5
"""The same while the shield is engaged (hysteresis) [-]."""
DEFAULT_CEILING = 0.9
"""Predicted |E| / delta' from which only the controller's command passes [-]."""
LAW_TOLERANCE = 0.002
"""A proposal within this (in |E| / delta') of the controller's prediction counts as no worse [-]."""
SAME_TURN_RATE_RADPS = 0.05
"""Above the ceiling, a proposal whose turn rate is this close to the controller's passes [rad/s]."""
SAME_SPEED_MPS = 0.01
"""... and whose forward speed is this close [m/s]."""
DEFAULT_LOOKAHEAD_STEPS = 1
"""Control periods the proposed command is predicted over [-]."""


class GeofenceShield(gym.Wrapper):
    """Keeps any policy inside the fence by substituting the Möbius law near the barrier.

    Args:
        env: a :class:`~geofence_mujoco.envs.GeofenceEnv` (possibly wrapped).
        engage: predicted |E| / delta' from which proposals are checked, in (0, 1].
        release: the same while the shield is engaged, in (0, engage].
        lookahead_steps: control periods of the one-step (or longer) prediction, >= 1.
        ceiling: predicted |E| / delta' from which only the controller's command passes,
            >= engage.

    Info keys added to the environment's: ``shield_active`` (the step's action was the
    controller's), ``nonfinite_action`` (the proposal had a NaN or infinite value and was
    replaced) and ``nonfinite_actions`` (such steps so far in this episode).

    Attributes:
        active: the shield is engaged (the hysteresis state).
        nonfinite_actions: proposals replaced for a NaN or infinite value in this episode.
    """

    def __init__(
        self,
        env: gym.Env,
        *,
        engage: float = DEFAULT_ENGAGE,
        release: float = DEFAULT_RELEASE,
        lookahead_steps: int = DEFAULT_LOOKAHEAD_STEPS,
        ceiling: float = DEFAULT_CEILING,
    ) -> None:
        super().__init__(env)
        if not (isinstance(engage, int | float) and 0.0 < engage <= 1.0):
            raise ConfigError("engage", engage, "must be a number in (0, 1]")
        if not (isinstance(release, int | float) and 0.0 < release <= engage):
            raise ConfigError("release", release, f"must be a number in (0, engage = {engage:g}]")
        if isinstance(lookahead_steps, bool) or not isinstance(lookahead_steps, int) or lookahead_steps < 1:
            raise ConfigError("lookahead_steps", lookahead_steps, "must be an integer >= 1")
        if not (isinstance(ceiling, int | float) and engage <= ceiling):
            raise ConfigError("ceiling", ceiling, f"must be a number >= engage = {engage:g}")
        self.ceiling = float(ceiling)
        self.engage = float(engage)
        self.release = float(release)
        self.lookahead_steps = lookahead_steps
        self.active = False
        self.nonfinite_actions = 0
        base = env.unwrapped
        base.track_law()
        facts = scenario_plant_facts(base.scenario)
        self._lag_s, self._turn_accel_radps2 = facts.lag_s, facts.turn_accel_max_radps2

    def reset(self, **kwargs):
        """Reset the environment; the shield starts disengaged."""
        obs, info = self.env.reset(**kwargs)
        self.restart()
        info.update(shield_active=False, nonfinite_action=False, nonfinite_actions=0)
        return obs, info

    def restart(self) -> None:
        """Forget the episode: disengaged, no non-finite proposals counted (a reset)."""
        self.active = False
        self.nonfinite_actions = 0

    def _same_command(self, action, law) -> bool:
        """Whether ``action`` sends (nearly) the controller's command ``law``."""
        base = self.env.unwrapped
        (v_a, w_a), (v_l, w_l) = (base.twist_of(base.command_for(a)) for a in (action, law))
        return abs(w_a - w_l) <= SAME_TURN_RATE_RADPS and abs(v_a - v_l) <= SAME_SPEED_MPS

    def predicted_error_ratio(self, action) -> float:
        """|E| / delta' at the end of the prediction for ``action`` (module docstring).

        Raises:
            gymnasium.error.ResetNeeded: no episode is running.
        """
        base = self.env.unwrapped
        base.check_steppable()
        dt = base.dt_s
        x, y, heading = carry_over_latency(*base.measured_pose, base.sent_twists, dt)
        speed, omega = base.twist_of(base.command_for(action))
        x, y, heading = predict_turn(
            x,
            y,
            heading,
            speed,
            base.encoder_twist[1],
            omega,
            self.lookahead_steps * dt,
            self._lag_s,
            self._turn_accel_radps2,
        )
        ratio = abs(complex(base.law.transformed_state(x, y, heading).error)) / base.law.barrier_delta
        return ratio if math.isfinite(ratio) else math.inf

    def step(self, action):
        """Step with ``action``, or with the controller's command where the shield engages
        or the action is not finite.

        Raises:
            gymnasium.error.ResetNeeded: before ``reset`` or after the episode ended.
        """
        sent, replaced, nonfinite = self.choose(action)
        obs, reward, terminated, truncated, info = self.env.step(sent)
        info.update(
            shield_active=replaced, nonfinite_action=nonfinite, nonfinite_actions=self.nonfinite_actions
        )
        return obs, reward, terminated, truncated, info

    def choose(self, action):
        """The shield's decision for the proposal ``action`` at the current measurement: (the
        action to send, whether it is the controller's, whether the proposal was not finite).
        Updates the hysteresis state and the non-finite count as ``step`` does (``step`` is
        this, then the environment's step; :class:`~geofence_mujoco.envs.GeofenceVectorShield`
        calls it per environment).

        Raises:
            gymnasium.error.ResetNeeded: before ``reset`` or after the episode ended.
        """
        base = self.env.unwrapped
        base.check_steppable()
        law = base.law_action()
        nonfinite = base.is_nonfinite_action(action)
        if nonfinite:
            self.nonfinite_actions += 1
        else:
            self.active = self._engages(action, law)
        replaced = nonfinite or self.active
        return (law if replaced else action), replaced, nonfinite

    def _engages(self, action, law) -> bool:
        """Whether the shield substitutes ``law`` for the finite proposal ``action``."""
        proposed = self.predicted_error_ratio(action)
        threshold = self.release if self.active else self.engage
        if proposed < threshold:
            return False
        if proposed < self.ceiling:
            return proposed > self.predicted_error_ratio(law) + LAW_TOLERANCE
        return not self._same_command(action, law)


def predict_turn(
    x_m: float,
    y_m: float,
    heading_rad: float,
    speed_mps: float,
    omega_now_radps: float,
    omega_cmd_radps: float,
    hold_s: float,
    lag_s: float,
    turn_accel_radps2: float,
) -> tuple[float, float, float]:
    """The pose after holding ``omega_cmd`` for ``hold_s`` and then stopping the turn.

    The turn rate moves from ``omega_now`` (the encoders') towards the command at
    ``turn_accel`` (instantly for an ideal drive), and once the hold ends the plant keeps
    turning for its lag and the time to brake the turn rate to zero. Each phase is one arc at
    the phase's mean turn rate.
    """
    if math.isinf(turn_accel_radps2):
        return arc(x_m, y_m, heading_rad, speed_mps, omega_cmd_radps, hold_s + lag_s)
    gap = omega_cmd_radps - omega_now_radps
    ramp_s = min(hold_s, abs(gap) / turn_accel_radps2)
    omega_end = omega_now_radps + math.copysign(turn_accel_radps2 * ramp_s, gap)
    turned = 0.5 * (omega_now_radps + omega_end) * ramp_s + omega_end * (hold_s - ramp_s)
    x_m, y_m, heading_rad = arc(x_m, y_m, heading_rad, speed_mps, turned / hold_s, hold_s)
    stop_s = lag_s + 0.5 * abs(omega_end) / turn_accel_radps2
    return arc(x_m, y_m, heading_rad, speed_mps, omega_end, stop_s)
