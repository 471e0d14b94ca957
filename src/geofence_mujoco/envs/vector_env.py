"""N geofence environments stepped at once, their physics on one ``mujoco.batch.Batch``.

:class:`GeofenceVectorEnv` is ``gymnasium.make_vec(ENV_ID, num_envs=N)``: N
:class:`~geofence_mujoco.envs.GeofenceEnv` episodes whose plants are the rows of one
:class:`~geofence_mujoco.physics.batch_plant.BatchPhysicsPlant`. What each environment keeps
of its own is the single environment's code, run per environment: each sub-environment draws
its start and sensor seed from its own generator, maps and saturates its action
(:meth:`GeofenceEnv.command_for`), records what was sent (:meth:`GeofenceEnv.record_sent`) and,
after the batch has stepped all rows once, counts and measures its step
(:meth:`GeofenceEnv.observe_step`: the sensor, the encoders, the tracked controller). The
observations, rewards, terminations and infos of all environments are then computed at once
by the array forms of the single environment's own methods (:meth:`GeofenceEnv.observations`,
:meth:`~GeofenceEnv.step_infos`, :meth:`~GeofenceEnv.exited`, :meth:`~GeofenceEnv.reward`),
which give each pose the bits the scalar ones give it: the law's array form is its scalar
arithmetic written out in reals (``MobiusLaw.transformed_state``). A reset builds the
sub-environment's fresh scalar ``PhysicsPlant`` at its new start, as ``GeofenceEnv.reset``
does, and copies its state into that environment's row (:meth:`BatchPhysicsPlant.restart_run`),
leaving the other rows alone. ``mujoco.batch`` steps each row bit for bit as ``mj_step`` steps
one ``MjData``, so with the same seeds and actions the observations, rewards, terminations,
truncations and ``infos`` equal those of ``gymnasium.vector.SyncVectorEnv`` over N
``GeofenceEnv`` exactly.

Autoreset follows Gymnasium 1.x's default, ``AutoresetMode.NEXT_STEP``: the step after one
that terminated or truncated resets that environment (unseeded: its generator goes on), its
action is ignored, and it returns the reset observation and info with reward 0 and neither
flag set. ``infos`` is a dict of per-environment arrays with ``_key`` masks (Gymnasium's
``VectorEnv._add_info``).

A row whose physics fails (MuJoCo warned, the robot tipped or lifted a wheel) raises
:class:`~geofence_mujoco.errors.SimulationError`, as the single environment's plant does;
the scalar environment with the same seed gives the full message. Rendering is not offered:
render one :class:`GeofenceEnv` instead.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.envs.geofence_env import GeofenceEnv, resolve_scenario
from geofence_mujoco.errors import ConfigError, SimulationError
from geofence_mujoco.physics.batch_plant import BATCH_THREADS, BatchPhysicsPlant


class BatchRow:
    """One environment's row of the batch, as the plant its :class:`GeofenceEnv` reads.

    ``pose`` and ``wheel_speeds`` compute exactly what ``PhysicsPlant`` computes from the same
    state; the batch, not this row, moves the physics.
    """

    def __init__(self, plant: BatchPhysicsPlant, run: int) -> None:
        self._plant, self._run = plant, run

    def pose(self) -> tuple[float, float, float]:
        """(x, y, heading) of the pose site [m, m, rad]."""
        return self._plant.run_pose(self._run)

    def wheel_speeds(self) -> tuple[float, float]:
        """Wheel surface speeds omega_wheel * radius [m/s]."""
        return self._plant.run_wheel_speeds(self._run)


class GeofenceVectorEnv(VectorEnv):
    """``num_envs`` geofence environments on one physics batch (see the module docstring).

    Args:
        num_envs: how many environments, >= 1.
        scenario: as :class:`GeofenceEnv` takes it; it must use the ``physics`` backend.
        render_mode: None only (render a single :class:`GeofenceEnv`).
        action: ``"omega"`` or ``"wheels"``, as :class:`GeofenceEnv`.
        terminate_on_exit: as :class:`GeofenceEnv`.
        nthread: C threads of the batch (0: all CPUs; default one, as the sweep's batches).

    Attributes:
        envs: the sub-environments (their observation, reward and sensor logic; their plants
            are views of the batch's rows). Read them, do not step them.
        physics: the :class:`BatchPhysicsPlant` of all rows.
        autoreset_pending: per environment, whether the next ``step`` resets it (its
            previous step terminated or truncated).
    """

    metadata: ClassVar[dict[str, Any]] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 1,
        scenario: Scenario | str | Path | None = None,
        render_mode: str | None = None,
        *,
        action: str = "omega",
        terminate_on_exit: bool = True,
        nthread: int = BATCH_THREADS,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ConfigError("num_envs", num_envs, "must be an integer >= 1")
        if render_mode is not None:
            raise ConfigError("render_mode", render_mode, "must be None (render a single GeofenceEnv)")
        base = resolve_scenario(scenario)
        if base.backend != "physics":
            raise ConfigError("backend", base.backend, "must be 'physics' for the vector environment")
        self.num_envs = num_envs
        self.render_mode = None
        self.envs = tuple(
            GeofenceEnv(base, action=action, terminate_on_exit=terminate_on_exit) for _ in range(num_envs)
        )
        first = self.envs[0]
        self.metadata = {**self.metadata, "render_fps": first.metadata["render_fps"]}
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.physics = BatchPhysicsPlant([base] * num_envs, nthread)
        self._rows = tuple(BatchRow(self.physics, i) for i in range(num_envs))
        self.autoreset_pending = np.zeros(num_envs, dtype=bool)
        self._started = False

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        """Reset every environment (seeds as ``SyncVectorEnv``: an int s gives s, s+1, ...;
        ``options`` go to each ``GeofenceEnv.reset``).

        ``options["reset_mask"]`` (a boolean array of ``num_envs``) resets only those
        environments, as ``SyncVectorEnv`` does; the observation then holds the others'
        latest ones.
        """
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(n)]
        else:
            seeds = list(seed)
        if len(seeds) != n:
            raise ValueError(f"seeds passed as a list must have num_envs = {n} entries, got {len(seeds)}")
        options = dict(options) if options is not None else None
        mask = np.ones(n, dtype=bool)
        if options is not None and "reset_mask" in options:
            mask = options.pop("reset_mask")
            if (
                not isinstance(mask, np.ndarray)
                or mask.shape != (n,)
                or mask.dtype != np.bool_
                or not mask.any()
            ):
                raise ValueError(
                    f"options['reset_mask'] must be a boolean array of shape ({n},) with a True value"
                )
            if not self._started:
                raise gym.error.ResetNeeded("reset every environment before a masked reset")
        else:
            self._observations = np.zeros(self.observation_space.shape, self.observation_space.dtype)
        infos: dict[str, Any] = {}
        for i in np.flatnonzero(mask):
            self._observations[i], info = self._reset_env(i, seed=seeds[i], options=options)
            infos = self._add_info(infos, info, i)
        self.autoreset_pending[mask] = False
        self._started = True
        return self._observations.copy(), infos

    def _reset_env(self, i: int, **kwargs):
        """Reset environment ``i`` and restart its batch row from its fresh scalar plant."""
        env = self.envs[i]
        obs, info = env.reset(**kwargs)
        self.physics.restart_run(i, env.plant)
        env.use_plant(self._rows[i])
        return obs, info

    def step(self, actions):
        """Step every environment with its row of ``actions`` (those whose previous step
        ended are reset instead, their action ignored).

        Raises:
            gymnasium.error.ResetNeeded: before the first ``reset``.
            ConfigError: a row of ``actions`` that is not one finite action (nothing moved).
            SimulationError: an environment's physics failed in this step.
        """
        if not self._started:
            raise gym.error.ResetNeeded("call reset() before step()")
        n = self.num_envs
        actions = np.asarray(actions)
        if actions.shape[:1] != (n,):
            raise ConfigError("actions", actions.shape, f"must have one row per environment ({n})")
        stepping = ~self.autoreset_pending
        envs = self.envs
        moving = np.flatnonzero(stepping)
        commands = [envs[i].command_for(actions[i]) for i in moving]
        v_left, v_right = np.zeros(n), np.zeros(n)
        for i, command in zip(moving, commands, strict=True):
            envs[i].record_sent(command)
            v_left[i], v_right[i] = command.v_left_mps, command.v_right_mps
        resets = {int(i): self._reset_env(i) for i in np.flatnonzero(~stepping)}
        rewards = np.zeros(n, dtype=np.float64)
        terminations = np.zeros(n, dtype=np.bool_)
        truncations = np.zeros(n, dtype=np.bool_)
        infos: dict[str, Any] = {}
        if commands:
            self.physics.apply(v_left, v_right, stepping)
            failed = self.physics.advance(stepping)
            if failed.any():
                failing = np.flatnonzero(failed).tolist()
                raise SimulationError(
                    f"the physics of environment(s) {failing} failed in this step; step a GeofenceEnv "
                    "with the same seed and actions for the message"
                )
            infos = self._finish_steps(moving, commands, rewards, terminations, truncations)
        for i, (obs, info) in resets.items():
            self._observations[i] = obs
            infos = self._add_info(infos, info, i)
        self.autoreset_pending = terminations | truncations
        return self._observations.copy(), rewards, terminations, truncations, infos

    def _finish_steps(self, moving, commands, rewards, terminations, truncations) -> dict[str, Any]:
        """``GeofenceEnv.finish_step`` of the environments ``moving`` (their plants moved), the
        per-environment parts (measurement, step count) in each environment, the observations,
        rewards, terminations and infos for all of them at once (``GeofenceEnv.observations``,
        ``step_infos``). Fills the arrays and this step's rows of the observations; returns the
        infos of those rows."""
        envs, first = self.envs, self.envs[0]
        stepped = [envs[i] for i in moving]
        true = np.array([env.observe_step() for env in stepped]).T
        measured = np.array([env.measured_pose for env in stepped]).T
        omega = np.array([env.sent_twist[1] for env in stepped])
        steps = np.array([env.steps for env in stepped], dtype=np.int64)
        saturated = np.array([command.saturated for command in commands], dtype=bool)
        errors = first.law.transformed_state(*np.concatenate((measured, true), axis=1)).error
        obs = first.observations(*measured, errors[: len(stepped)])
        values = first.step_infos(*true, saturated, steps, errors[len(stepped) :])
        terminated = np.asarray(first.exited(values["fence_margin_m"]), dtype=bool)
        truncated = steps >= first.max_episode_steps
        for env, ended in zip(stepped, (terminated | truncated).tolist(), strict=True):
            env.end_step(ended)
        self._observations[moving] = obs
        rewards[moving] = first.reward(obs[:, 4].astype(np.float64), omega)
        terminations[moving], truncations[moving] = terminated, truncated
        mask = np.zeros(self.num_envs, dtype=np.bool_)
        mask[moving] = True
        infos: dict[str, Any] = {}
        for key, column in values.items():
            full = np.zeros(self.num_envs, dtype=column.dtype)
            full[moving] = column
            infos[key], infos[f"_{key}"] = full, mask.copy()
        return infos

    def close_extras(self, **kwargs: Any) -> None:
        """Close the sub-environments."""
        for env in self.envs:
            env.close()
