"""Policies on the environment's observations: the Möbius law as an expert, and adversaries.

Each policy is a callable ``policy(obs) -> action`` with ``reset(seed=None)`` to call at the
start of every episode. The adversaries are what the shield is tested and measured against
(``scripts/shield_evidence.py``); all act in the ``omega`` mode except :class:`RandomPolicy`,
which samples whatever action space it is given.
"""

from __future__ import annotations

import math

import numpy as np

from geofence_mujoco.loop.assembly import make_controller


def _heading(obs: np.ndarray) -> float:
    return math.atan2(float(obs[3]), float(obs[2]))


class MobiusPolicy:
    """The scenario's controller (the Möbius law behind the robust layer) on observations.

    It sees only the observation, so it runs without the encoder-speed feedback the
    environment's own controller gets (it assumes ``robot.speed``) and keeps the history of
    its own commands, saturated as the environment saturates them, for the robust layer's
    latency and course compensation.

    Args:
        env: the environment (possibly wrapped) whose scenario and law it uses.
    """

    def __init__(self, env) -> None:
        self._env = env.unwrapped
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        """Forget the previous episode (a fresh controller)."""
        base = self._env
        self._controller = make_controller(base.scenario, base.law)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """The controller's action for ``obs``."""
        base = self._env
        command = self._controller.command((float(obs[0]), float(obs[1]), _heading(obs)), None)
        action = base.action_of(command)
        self._controller.sent(base.command_for(action))
        return action


class RandomPolicy:
    """Uniform samples of the action space, seeded by :meth:`reset`."""

    def __init__(self, env) -> None:
        self._space = env.action_space
        self.reset()

    def reset(self, seed: int | None = None) -> None:
        """Reseed the sampler."""
        self._space.seed(seed)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """A random action."""
        return self._space.sample()


class StraightPolicy:
    """Always straight ahead (omega = 0)."""

    def __init__(self, env) -> None:
        del env

    def reset(self, seed: int | None = None) -> None:
        """Nothing to forget."""

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """omega = 0."""
        return np.zeros(1, np.float32)


class TowardFencePolicy:
    """Always the full turn rate towards the outward normal of the fence, then straight out
    (bang-bang on the heading error to the direction away from the fence's centre)."""

    def __init__(self, env) -> None:
        base = env.unwrapped
        self._center = base.fence.center
        self._omega = base.omega_max_radps

    def reset(self, seed: int | None = None) -> None:
        """Nothing to forget."""

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """+-omega_max towards the outward direction."""
        out = math.atan2(float(obs[1]) - self._center.imag, float(obs[0]) - self._center.real)
        error = math.remainder(out - _heading(obs), 2.0 * math.pi)
        return np.array([math.copysign(self._omega, error)], np.float32)


class SpinPolicy:
    """Always the full turn rate against the orbit's direction (clockwise for a ccw orbit)."""

    def __init__(self, env) -> None:
        base = env.unwrapped
        sign = -1.0 if base.scenario.geometry.orbit.direction == "ccw" else 1.0
        self._omega = sign * base.omega_max_radps

    def reset(self, seed: int | None = None) -> None:
        """Nothing to forget."""

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """-+omega_max."""
        return np.array([self._omega], np.float32)


POLICIES = {
    "random": RandomPolicy,
    "straight": StraightPolicy,
    "toward_fence": TowardFencePolicy,
    "spin": SpinPolicy,
    "mobius": MobiusPolicy,
}
"""The policies by name (``scripts/shield_evidence.py``)."""
