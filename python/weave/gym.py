"""The upper level of the bi-level controller as a Gymnasium environment.

Observation: ``Box(0, inf, (3 * cells * D + 1,))``: per cell the lane-change occupancy, the vehicle
count (over the cell's jam count) and the mean speed (over the speed limit) for the past D = 5
upper-level steps, then the penetration rate (layout in docs/upper.md). Action: ``Box(-1, 1,
(5 * cells,))``: per cell the MPC weights (effort, exit-x, exit-y, vel, acc) as
conventional x 10^a (3 per cell, HLC parameters, with ``lower="hlc"``). One ``step`` holds the
action for one upper-level period (1 s: five 0.2-s simulation steps). The reward is
speed + flow - 2 misses, the flow term counting the vehicles that leave on their destination
(``[reward] flow = "exits"`` in the env config for the paper's, which counts every passage;
docs/upper.md); its terms are in ``info``. ``reset(seed=...)`` is deterministic; the
penetration rate of an episode comes from ``options={"penetration": p}`` or the env's
``penetration`` argument, or is drawn from ``penetrations`` with the reset's seed.

The episode ends (``terminated``) at the end of the scenario's measured duration. The MPC and the
HV predictor run in Rust without the GIL.
"""

from __future__ import annotations

from typing import Any, Optional, Sequence

import gymnasium as gym
import numpy as np

from . import _core


class WeaveUpperEnv(gym.Env):
    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: Any = None,
        predictor: str = "evolve",
        penetration: Optional[float] = None,
        penetrations: Sequence[float] = (0.2, 0.4, 0.6, 0.8, 1.0),
        config: Optional[str] = None,
        lower: Optional[str] = None,
        base_seed: int = 100,
    ):
        super().__init__()
        self._env = _core.UpperEnv(scenario, predictor=predictor, config=config, lower=lower)
        self.penetration = penetration
        self.penetrations = tuple(float(p) for p in penetrations)
        self.base_seed = int(base_seed)
        n_obs, n_act = self._env.observation_len, self._env.action_len
        self.observation_space = gym.spaces.Box(0.0, np.inf, shape=(n_obs,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)
        self._episode = 0
        self._running = False

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        options = options or {}
        # The simulation seed: the reset's seed, else one drawn from the env's generator (itself
        # seeded by the first seeded reset), so that a seeded sequence of resets repeats.
        sim_seed = int(seed) if seed is not None else self.base_seed + int(self.np_random.integers(0, 2**31 - 1))
        p = options.get("penetration", self.penetration)
        if p is None:
            p = self.penetrations[int(self.np_random.integers(0, len(self.penetrations)))]
        obs = np.asarray(self._env.reset(sim_seed, float(p)), dtype=np.float32)
        self._running = True
        self._episode += 1
        return obs, {"seed": sim_seed, "penetration": float(p)}

    def step(self, action):
        a = np.asarray(action, dtype=np.float32).reshape(-1)
        obs, reward, (speed, flow, miss), done = self._env.step(a.tolist())
        info = {"reward_speed": speed, "reward_flow": flow, "reward_miss": miss}
        return np.asarray(obs, dtype=np.float32), float(reward), bool(done), False, info

    @property
    def cells(self) -> int:
        return self._env.cells

    @property
    def episode_steps(self) -> int:
        return self._env.episode_steps
