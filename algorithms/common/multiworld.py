"""One env over several worlds: each episode runs on a world drawn from the env's seeded RNG.

The paper trains one VOILA policy on road tracks 1 and 2 (Karnan et al. 2022, Sec. V-A); each world
keeps its own wrapped env (and so its own demonstration reward). Sub-envs must share observation and
action spaces. ``info["world_id"]`` names the world of the current episode.
"""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium


class WorldSwitchEnv(gymnasium.Env):
    """Round of episodes over ``envs`` (already wrapped); world and sub-env seeds flow from ``reset(seed)``."""

    metadata = {"render_modes": []}

    def __init__(self, envs: Sequence[gymnasium.Env], world_ids: Sequence[str]):
        if not envs or len(envs) != len(world_ids):
            raise ValueError(f"WorldSwitchEnv: need one env per world id, got {len(envs)} envs, {len(world_ids)} ids")
        first = envs[0]
        for wid, env in zip(world_ids, envs, strict=True):
            if env.observation_space != first.observation_space or env.action_space != first.action_space:
                raise ValueError(f"WorldSwitchEnv: {wid} has different spaces than {world_ids[0]}; "
                                 "build every world with the same rig, resolution and policy input")
        self.envs = list(envs)
        self.world_ids = list(world_ids)
        self.observation_space = first.observation_space
        self.action_space = first.action_space
        self.current = 0

    @property
    def world_id(self) -> str:
        return self.world_ids[self.current]

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.current = int(self.np_random.integers(len(self.envs)))
        sub_seed = int(self.np_random.integers(0, 2**31 - 1))
        obs, info = self.envs[self.current].reset(seed=sub_seed, options=options)
        return obs, {**info, "world_id": self.world_id}

    def step(self, action):
        obs, reward, terminated, truncated, info = self.envs[self.current].step(action)
        return obs, reward, terminated, truncated, {**info, "world_id": self.world_id}

    def close(self) -> None:
        for env in self.envs:
            env.close()
        super().close()

