"""The paper's benchmark tasks as Gymnasium environments, stepped in Rust.

=========================  ============  ==========================================
id                         Rust kind     task
=========================  ============  ==========================================
``pgpe/CartPole-v0``       ``cartpole``  extended pole balancing (paper §3.1)
``pgpe/FlexCube-v0``       ``flexcube``  FlexCube walking (§3.2)
``pgpe/Biped-v0``          ``biped``     biped robust standing (§3.3)
``pgpe/ShipSteering-v0``   ``ship``      ship steering (§3.4)
``pgpe/Grasp-v0``          ``grasp``     grasping arm (§3.5; ``phase=`` 1 … 4)
``pgpe/Rastrigin-v0``      ``rastrigin`` the Rastrigin function as a one-step task
=========================  ============  ==========================================

Keywords of ``gymnasium.make("pgpe/ShipSteering-v0", noise=False)`` are the fields of
the task's ``env = { kind = … }`` table in an experiment file (same names, defaults and
errors). Observations and actions are float64 boxes; actions are clipped to the box, as
in the Rust episode loop; the task's time limit truncates.

``render_mode="rgb_array"`` (FlexCube, biped, ship steering, grasping) makes ``render()``
return the current state as a ``uint8`` array of shape (height, width, 3), drawn in Rust
with the pictures of ``pgpe render``: FlexCube (270, 480, 3), ship (320, 640, 3), biped
and arm (420, 420, 3). The cart-pole and Rastrigin have no picture (their
``metadata["render_modes"]`` is empty). ``metadata["render_fps"]`` is the task's control
rate (steps per second of the task's time: 50, 0.25 for the ship, 100 for the robots).
"""

import json

import gymnasium
import numpy as np
from gymnasium import spaces

from . import _pgpe
from ._common import settings_json

#: Gymnasium id → the Rust environment kind.
ENV_IDS = {
    "pgpe/CartPole-v0": "cartpole",
    "pgpe/FlexCube-v0": "flexcube",
    "pgpe/Biped-v0": "biped",
    "pgpe/ShipSteering-v0": "ship",
    "pgpe/Grasp-v0": "grasp",
    "pgpe/Rastrigin-v0": "rastrigin",
}


class PgpeEnv(gymnasium.Env):
    """One task of ``pgpe-envs`` (kind `kind`, settings `fields`) as a ``gymnasium.Env``."""

    #: The modes of the tasks with a picture; each instance's ``metadata`` says its own.
    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, kind, render_mode=None, **fields):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"invalid value for `render_mode`: {render_mode!r} (None or 'rgb_array')")
        self.kind = kind
        self._env = _pgpe.Env(kind, settings_json(fields), frames=render_mode is not None)
        drawn = self._env.frame_size is not None
        period = self._env.control_period
        self.metadata = {"render_modes": ["rgb_array"] if drawn else []}
        if period is not None:
            self.metadata["render_fps"] = 1.0 / period
        self.config = json.loads(self._env.config_json())
        lo, hi = self._env.observation_bounds()
        self.observation_space = spaces.Box(np.array(lo), np.array(hi), dtype=np.float64)
        lo, hi = self._env.action_bounds()
        self.action_space = spaces.Box(np.array(lo), np.array(hi), dtype=np.float64)
        self.render_mode = render_mode
        self.max_steps = self._env.max_steps
        self.max_return = self._env.max_return

    def default_policy(self):
        """The paper's controller for this task (a policy dict, as in saved files)."""
        return json.loads(self._env.default_policy_json())

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is None and not hasattr(self, "_seeded"):
            # Gymnasium's contract: an unseeded first reset is random; draw a seed from
            # the environment's own generator (itself seeded by the operating system).
            seed = int(self.np_random.integers(0, 2**63))
        self._seeded = True
        obs = self._env.reset(None if seed is None else int(seed) % 2**64)
        return obs, {}

    def step(self, action):
        a = np.ascontiguousarray(action, dtype=np.float64).reshape(-1)
        obs, reward, terminated, truncated = self._env.step(a)
        info = dict(self._env.episode_metrics()) if (terminated or truncated) else {}
        return obs, float(reward), bool(terminated), bool(truncated), info

    def render(self):
        """The current state as a ``uint8`` array (height, width, 3) with
        ``render_mode="rgb_array"``; None without a render mode."""
        if self.render_mode is None:
            return None
        return self._env.render()


def register_all():
    """Registers every task under the ``pgpe/`` namespace (idempotent)."""
    registry = gymnasium.envs.registration.registry
    for env_id, kind in ENV_IDS.items():
        if env_id not in registry:
            gymnasium.register(id=env_id, entry_point=PgpeEnv, kwargs={"kind": kind}, disable_env_checker=False)
