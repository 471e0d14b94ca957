"""The Möbius shield on a :class:`~geofence_mujoco.envs.GeofenceVectorEnv`: one shield per environment.

The shield's decision reads one environment's measurement, sent commands, encoder twist and
controller (:class:`~geofence_mujoco.envs.GeofenceShield`), all of which a vector
environment's sub-environments hold as a single environment does. So
:class:`GeofenceVectorShield` keeps a :class:`GeofenceShield` per sub-environment (which
makes it track the scenario's controller), asks each for its decision on its row of the
actions (:meth:`GeofenceShield.choose`), and steps the vector environment once with the
decided actions. An environment that autoresets in this step ignores its action, as without
the shield, and its shield restarts as ``GeofenceShield.reset`` restarts it. With the same
seeds and proposals the results equal ``SyncVectorEnv`` over N ``GeofenceShield(GeofenceEnv)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import VectorWrapper

from geofence_mujoco.envs.shield import GeofenceShield
from geofence_mujoco.envs.vector_env import GeofenceVectorEnv


class GeofenceVectorShield(VectorWrapper):
    """:class:`GeofenceShield` on each environment of a :class:`GeofenceVectorEnv`.

    Args:
        env: the vector environment (possibly wrapped), before its first ``reset``.
        **shield_options: ``engage``, ``release``, ``lookahead_steps``, ``ceiling``, as
            :class:`GeofenceShield` takes them, for every environment.

    Info keys added (arrays with ``_key`` masks): ``shield_active``, ``nonfinite_action``,
    ``nonfinite_actions``, as :class:`GeofenceShield` adds them per environment.

    Attributes:
        shields: the per-environment shields (``active``, ``nonfinite_actions``).
    """

    def __init__(self, env, **shield_options: Any) -> None:
        super().__init__(env)
        base = env.unwrapped
        if not isinstance(base, GeofenceVectorEnv):
            raise TypeError(f"GeofenceVectorShield needs a GeofenceVectorEnv, got {type(base).__name__}")
        self.shields = tuple(GeofenceShield(sub, **shield_options) for sub in base.envs)

    def reset(self, *, seed=None, options=None):
        """Reset the environments; the reset ones' shields start disengaged."""
        mask = None if options is None else options.get("reset_mask")
        obs, infos = self.env.reset(seed=seed, options=options)
        for i, shield in enumerate(self.shields):
            if mask is None or mask[i]:
                shield.restart()
                infos = self._shield_info(infos, i, replaced=False, nonfinite=False)
        return obs, infos

    def step(self, actions):
        """Step with each environment's proposal, or its controller's command where its shield
        engages or the proposal is not finite."""
        base = self.env.unwrapped
        resetting = base.autoreset_pending.copy()
        proposals = np.asarray(actions)
        sent = np.array(proposals, dtype=np.result_type(proposals.dtype, np.float32), copy=True)
        decisions = {}
        for i, shield in enumerate(self.shields):
            if resetting[i]:
                shield.restart()
                decisions[i] = (False, False)
            else:
                sent[i], replaced, nonfinite = shield.choose(proposals[i])
                decisions[i] = (replaced, nonfinite)
        obs, rewards, terminations, truncations, infos = self.env.step(sent)
        for i, (replaced, nonfinite) in decisions.items():
            infos = self._shield_info(infos, i, replaced=replaced, nonfinite=nonfinite)
        return obs, rewards, terminations, truncations, infos

    def _shield_info(
        self, infos: dict[str, Any], i: int, *, replaced: bool, nonfinite: bool
    ) -> dict[str, Any]:
        """``infos`` with environment ``i``'s shield keys, as ``GeofenceShield`` adds them."""
        info = {
            "shield_active": bool(replaced),
            "nonfinite_action": bool(nonfinite),
            "nonfinite_actions": self.shields[i].nonfinite_actions,
        }
        return self.env.unwrapped._add_info(infos, info, i)
