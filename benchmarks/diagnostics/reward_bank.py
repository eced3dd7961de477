"""A fixed bank of rollouts per world, to rank rewards against the true progress before any RL.

Every rollout is a pose sequence on the world, from the imitator's camera: driven in the env where a
policy drives it (the scripted expert, the expert with steering noise, holding the controls, random
actions), or computed from the expert's poses where a behaviour is a geometric edit of the expert's path
(a lateral offset, driving part of the route and parking until the time limit, the route driven
backwards). All frames are then rendered at the poses (``EgoCameraEnv.render_pose``, exactly what ``step``
observes for the imitators' rigid rigs) at the reward's and the policy's resolution. True progress
[m along the route] comes from the env's own progress reward for driven rollouts and from the expert pose
each frame was rendered at for computed ones.

A bank is fixed by its :class:`BankRecipe` (world, spawn seed, behaviours, resolutions) and the worlds'
code version (``envs.demos.code_version``); it is cached as one ``.npz`` (no pickle) under
``$VOILA_CACHE/reward-bank/`` and rebuilt bit-identically from the recipe (a test checks it).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from core.config import Config, ConfigError, require

BANK_VERSION = 1
"""Bump when a bank's construction changes: cached banks of older versions are rebuilt."""
KIND_ORDER = ("expert", "noise", "offset", "park", "zero", "random", "backwards")
"""The behaviour families of a bank, in the order its rollouts are listed."""
DRIVE_RENDER_PX = 16
"""Resolution of the env while a rollout is driven [px]: only poses are kept; frames are rendered later."""


@dataclasses.dataclass
class BankRecipe(Config):
    """What a bank holds. ``recipe_for(world_id)`` fills the domain's defaults (offsets, backwards)."""

    world_id: str = "voila/Road-01-v0"
    """The world (a registered id, python -m envs list)."""
    rig: str = ""
    """The imitator's camera the rollouts are seen from; "" = the world's imitator rig (road car, hallway robot)."""
    seed: int = 1000
    """Spawn seed of every rollout (``reset(seed)``; the noise and random actions draw from it too). Not the
    demonstration's seed (0), so the bank's expert is another drive of the route, not the demo itself."""
    reward_px: int = 128
    """Resolution of the frames rewards on keypoints see [px] (``voila.reward.resolution_px``)."""
    policy_px: int = 64
    """Resolution of the frames the RAE encodes for GAIfO's discriminator [px] (``rae.resolution_px``)."""
    steer_noise: tuple[float, ...] = (0.5, 1.0, 2.0)
    """Std of the Gaussian noise added to the expert's steering action at each level (actions are in [-1, 1]).
    Measured from spawn seed 1000: on the road 0.5 and 1.0 still finish (the pursuit corrects), 2.0 leaves the
    road after about 80 m; in the hallway 0.5 finishes the lap, 1.0 and 2.0 hit a wall after 23 m and 4 m."""
    offsets_m: tuple[float, ...] = (1.0, 2.0)
    """Lateral offsets of the expert's path to the left [m] (road: towards the centre line, away from the
    parked cars)."""
    park_fractions: tuple[float, ...] = (0.25, 0.5)
    """Drive the expert's path to this fraction of its progress, then stand there until the time limit."""
    zero_action: bool = True
    """Hold the spawn's controls (the zero action every step: ``envs.experts`` ``straight``)."""
    random_actions: bool = True
    """Uniform random actions in [-1, 1] every step (what SAC does before ``learning_starts``)."""
    backwards: bool = False
    """The expert's path driven in reverse, facing the other way (hallway loops)."""
    max_steps: int = 0
    """Time limit [steps] of every rollout; 0 = the world's own (road 200, hallway 400)."""

    def validate(self) -> None:
        require(bool(self.world_id), "bank.world_id is empty; give a world id, e.g. voila/Road-01-v0")
        require(16 <= self.reward_px <= 512, f"bank.reward_px must be in 16..512, got {self.reward_px}")
        require(16 <= self.policy_px <= 512, f"bank.policy_px must be in 16..512, got {self.policy_px}")
        require(all(s > 0 for s in self.steer_noise), f"bank.steer_noise levels must be > 0, got {self.steer_noise}")
        require(all(0 < f < 1 for f in self.park_fractions),
                f"bank.park_fractions must be in (0, 1), got {self.park_fractions}")
        require(self.max_steps >= 0, f"bank.max_steps must be >= 0 (0 = the world's limit), got {self.max_steps}")


def recipe_for(world_id: str, **fields: Any) -> BankRecipe:
    """The default recipe of ``world_id``'s domain: road offsets 1 and 2 m; hallway 0.5 m and backwards."""
    import envs  # noqa: F401  (registers the worlds)
    from envs import registry

    domain = registry.get_world(world_id).domain
    defaults: dict[str, Any] = {"offsets_m": (1.0, 2.0)} if domain == "road" else {
        "offsets_m": (0.5,), "backwards": True}
    return BankRecipe(world_id=world_id, **{**defaults, **fields})


@dataclasses.dataclass
class BankRollout:
    """One behaviour of the bank. N = length_steps + 1 frames (the spawn's first).

    poses float64 [N, 3] (x_m, y_m, yaw_rad); actions float32 [N-1, 2]; progress_m float64 [N] along the
    route from the rollout's first pose; terminated: the env ended it (collision / off the route);
    frames uint8 [N, R, R, 3] at the reward's resolution; policy_frames uint8 [N, P, P, 3] at the policy's.
    """

    name: str
    kind: str
    poses: np.ndarray
    actions: np.ndarray
    progress_m: np.ndarray
    terminated: bool
    frames: np.ndarray
    policy_frames: np.ndarray

    @property
    def length_steps(self) -> int:
        return len(self.actions)

    @property
    def true_progress_m(self) -> float:
        """Distance along the route from the first pose to the last [m] (negative: driven backwards)."""
        return float(self.progress_m[-1] - self.progress_m[0])


@dataclasses.dataclass
class Bank:
    """A world's rollouts (listed in :data:`KIND_ORDER`), the recipe that made them and the time limit."""

    recipe: BankRecipe
    rollouts: list[BankRollout]
    time_limit_steps: int
    code_version: str = ""

    def by_name(self) -> dict[str, BankRollout]:
        return {r.name: r for r in self.rollouts}

    def expert(self) -> BankRollout:
        experts = [r for r in self.rollouts if r.kind == "expert"]
        if len(experts) != 1:
            raise ValueError(f"bank of {self.recipe.world_id}: needs exactly one expert rollout, has {len(experts)}")
        return experts[0]


# -- driven rollouts --------------------------------------------------------------------------------------
@dataclasses.dataclass
class _Driven:
    poses: np.ndarray
    actions: np.ndarray
    progress_m: np.ndarray
    terminated: bool


def _drive(env: Any, act, seed: int, max_steps: int) -> _Driven:
    """One episode with ``act(obs, info) -> action`` (envs.rollout); progress from the env's progress reward."""
    from envs.rollout import rollout

    run = rollout(env, act, seed, max_steps=max_steps)
    # the env's reward is the progress made in each step [m] (envs.base.EgoCameraEnv.step)
    progress = np.concatenate([[0.0], np.cumsum(run.rewards)])
    return _Driven(run.poses, run.actions, progress, bool(run.terminated))


def _noise_seed(seed: int, level_index: int, stream: int) -> np.random.Generator:
    return np.random.default_rng([int(seed), int(stream), int(level_index)])


def drive_expert(env: Any, seed: int, max_steps: int) -> _Driven:
    base = env.unwrapped
    return _drive(env, lambda obs, info: base.expert_action(0.0), seed, max_steps)


def drive_noisy_expert(env: Any, seed: int, max_steps: int, steer_std: float, level_index: int) -> _Driven:
    """The expert with Gaussian noise of std ``steer_std`` on its steering action (clipped to [-1, 1])."""
    base = env.unwrapped
    rng = _noise_seed(seed, level_index, stream=1)

    def act(obs, info) -> np.ndarray:
        action = np.asarray(base.expert_action(0.0), np.float64).copy()
        action[0] += rng.normal(0.0, steer_std)
        return np.clip(action, -1.0, 1.0).astype(np.float32)

    return _drive(env, act, seed, max_steps)


def drive_zero(env: Any, seed: int, max_steps: int) -> _Driven:
    zero = np.zeros(2, np.float32)
    return _drive(env, lambda obs, info: zero, seed, max_steps)


def drive_random(env: Any, seed: int, max_steps: int) -> _Driven:
    rng = _noise_seed(seed, 0, stream=2)
    return _drive(env, lambda obs, info: rng.uniform(-1.0, 1.0, 2).astype(np.float32), seed, max_steps)


# -- rollouts computed from the expert's path ---------------------------------------------------------------
def offset_path(expert: _Driven, offset_m: float) -> _Driven:
    """The expert's poses moved ``offset_m`` to the left of each heading; same actions and progress."""
    from algorithms.voila.diagnose import shifted_poses

    return _Driven(shifted_poses(expert.poses, lateral_m=offset_m), expert.actions.copy(), expert.progress_m.copy(),
                   False)


def parked_path(expert: _Driven, fraction: float, time_limit_steps: int) -> _Driven:
    """The expert's path up to ``fraction`` of its progress, then the last pose held until the time limit.

    Standing still is the zero action once stopped; the expert's actions until then. The car stops at once
    (no braking distance): the reward sees the behaviour, not the deceleration.
    """
    total_m = expert.progress_m[-1] - expert.progress_m[0]
    stop = int(np.searchsorted(expert.progress_m - expert.progress_m[0], fraction * total_m))
    stop = min(max(stop, 1), len(expert.poses) - 1)
    n_parked = max(time_limit_steps + 1 - (stop + 1), 0)
    poses = np.concatenate([expert.poses[: stop + 1], np.repeat(expert.poses[stop: stop + 1], n_parked, axis=0)])
    actions = np.concatenate([expert.actions[:stop], np.zeros((n_parked, 2), np.float32)])
    progress = np.concatenate([expert.progress_m[: stop + 1], np.full(n_parked, expert.progress_m[stop])])
    return _Driven(poses, actions.astype(np.float32), progress, False)


def backwards_path(expert: _Driven) -> _Driven:
    """The expert's poses in reverse order, turned round: the route driven the wrong way.

    Progress runs back down the expert's (ending at minus the expert's progress); the actions are the
    expert's reversed, steering mirrored (the turn is the other way round).
    """
    poses = expert.poses[::-1].copy()
    poses[:, 2] = (poses[:, 2] + np.pi + np.pi) % (2 * np.pi) - np.pi
    actions = expert.actions[::-1].copy()
    actions[:, 0] *= -1.0
    progress = expert.progress_m[-1] - expert.progress_m[::-1]
    return _Driven(poses, actions.astype(np.float32), -progress, False)


# -- the whole bank --------------------------------------------------------------------------------------
def _plan(recipe: BankRecipe) -> list[tuple[str, str]]:
    """(name, kind) of every rollout of ``recipe``, in :data:`KIND_ORDER`."""
    plan = [("expert", "expert")]
    plan += [(f"noise-{s:g}", "noise") for s in recipe.steer_noise]
    plan += [(f"offset-{m:g}m", "offset") for m in recipe.offsets_m]
    plan += [(f"park-{round(100 * f):d}%", "park") for f in recipe.park_fractions]
    if recipe.zero_action:
        plan.append(("zero-action", "zero"))
    if recipe.random_actions:
        plan.append(("random", "random"))
    if recipe.backwards:
        plan.append(("backwards", "backwards"))
    return plan


def render_poses(env: Any, poses: np.ndarray, resolution_px: int, rig: Any) -> np.ndarray:
    """Frames uint8 [N, R, R, 3] of ``rig`` at each pose (time_s = step * dt, as ``diagnose.render_path``)."""
    base = env.unwrapped
    dt_s = float(base.dt_s)
    if rig.handheld:  # the picture moves with time even where the pose does not
        return np.stack([base.render_pose(p, resolution_px, rig, time_s=i * dt_s) for i, p in enumerate(poses)])
    # a rigid rig sees the same picture at the same pose: a parked car is rendered once
    seen: dict[bytes, np.ndarray] = {}
    frames = []
    for i, p in enumerate(poses):
        key = np.asarray(p, np.float64).tobytes()
        if key not in seen:
            seen[key] = base.render_pose(p, resolution_px, rig, time_s=i * dt_s)
        frames.append(seen[key])
    return np.stack(frames)


def imitator_rig(recipe: BankRecipe) -> Any:
    from envs import registry

    return registry.get_rig(recipe.world_id, recipe.rig or registry.get_world(recipe.world_id).imitator_rig)


def time_limit(recipe: BankRecipe) -> int:
    from envs import registry

    return int(recipe.max_steps or registry.get_world(recipe.world_id).max_episode_steps)


def build_bank(recipe: BankRecipe, progress: bool = True) -> Bank:
    """Drive and render every rollout of ``recipe`` (deterministic: same recipe and worlds, same arrays)."""
    import gymnasium

    import envs  # noqa: F401
    from envs.demos import code_version

    rig = imitator_rig(recipe)
    limit = time_limit(recipe)
    env = gymnasium.make(recipe.world_id, rig=rig, resolution=DRIVE_RENDER_PX, max_episode_steps=limit)
    try:
        expert = drive_expert(env, recipe.seed, limit)
        noise = {f"noise-{s:g}": s for s in recipe.steer_noise}
        paths: dict[str, _Driven] = {}
        for name, kind in tqdm(_plan(recipe), desc=f"bank {recipe.world_id}", disable=not progress, leave=False):
            if kind == "expert":
                paths[name] = expert
            elif kind == "noise":
                paths[name] = drive_noisy_expert(env, recipe.seed, limit, noise[name], list(noise).index(name))
            elif kind == "offset":
                paths[name] = offset_path(expert, recipe.offsets_m[[f"offset-{m:g}m" for m in recipe.offsets_m]
                                                                    .index(name)])
            elif kind == "park":
                fraction = recipe.park_fractions[[f"park-{round(100 * f):d}%" for f in recipe.park_fractions]
                                                 .index(name)]
                paths[name] = parked_path(expert, fraction, limit)
            elif kind == "zero":
                paths[name] = drive_zero(env, recipe.seed, limit)
            elif kind == "random":
                paths[name] = drive_random(env, recipe.seed, limit)
            else:
                paths[name] = backwards_path(expert)
        rollouts = []
        kinds = dict(_plan(recipe))
        for name, path in tqdm(paths.items(), desc="render", disable=not progress, leave=False):
            rollouts.append(BankRollout(
                name=name, kind=kinds[name], poses=path.poses, actions=path.actions, progress_m=path.progress_m,
                terminated=path.terminated, frames=render_poses(env, path.poses, recipe.reward_px, rig),
                policy_frames=render_poses(env, path.poses, recipe.policy_px, rig)))
    finally:
        env.close()
    return Bank(recipe=recipe, rollouts=rollouts, time_limit_steps=limit, code_version=code_version())


# -- storage ---------------------------------------------------------------------------------------------
ARRAY_FIELDS = ("poses", "actions", "progress_m", "frames", "policy_frames")


def save_bank(bank: Bank, path: str | Path) -> Path:
    """Write ``bank`` as one ``.npz`` (arrays ``<name>.<field>``, a JSON header; no pickle), atomically."""
    from core.atomic import atomic_path

    header = {"recipe": bank.recipe.to_dict(), "time_limit_steps": bank.time_limit_steps,
              "code_version": bank.code_version, "bank_version": BANK_VERSION,
              "rollouts": [{"name": r.name, "kind": r.kind, "terminated": r.terminated} for r in bank.rollouts]}
    arrays = {f"{r.name}.{field}": getattr(r, field) for r in bank.rollouts for field in ARRAY_FIELDS}
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    path = Path(path)
    with atomic_path(path) as tmp:
        np.savez_compressed(tmp, **arrays)
    return path


def load_bank(path: str | Path) -> Bank:
    """Read a bank written by :func:`save_bank` (``allow_pickle=False``); a bad file names itself."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            header = json.loads(bytes(data["header"]).decode())
            rollouts = [BankRollout(name=r["name"], kind=r["kind"], terminated=bool(r["terminated"]),
                                    **{f: np.array(data[f"{r['name']}.{f}"]) for f in ARRAY_FIELDS})
                        for r in header["rollouts"]]
    except (OSError, KeyError, ValueError) as err:
        raise ValueError(f"reward bank {path} is unreadable ({err}); delete it and it is rebuilt") from None
    recipe = BankRecipe.from_dict(header["recipe"])
    return Bank(recipe=recipe, rollouts=rollouts, time_limit_steps=int(header["time_limit_steps"]),
                code_version=header["code_version"])


def bank_key(recipe: BankRecipe) -> str:
    """Content key of a bank: its recipe, the worlds' code version and :data:`BANK_VERSION`."""
    from core.cache import content_key
    from envs.demos import code_version

    return content_key({"recipe": recipe.to_dict(), "worlds_code": code_version(), "version": BANK_VERSION})


def bank_path(recipe: BankRecipe, cache_dir: str | Path | None = None) -> Path:
    from core.cache import cache_root

    name = recipe.world_id.replace("/", "_")
    return cache_root(cache_dir) / "reward-bank" / f"{name}-s{recipe.seed}-{bank_key(recipe)}.npz"


def cached_bank(recipe: BankRecipe, cache_dir: str | Path | None = None, progress: bool = True) -> Bank:
    """The bank of ``recipe``: loaded from the cache, or built and cached (an unreadable file is rebuilt)."""
    path = bank_path(recipe, cache_dir)
    if path.is_file():
        try:
            return load_bank(path)
        except (ValueError, ConfigError):
            path.unlink(missing_ok=True)
    bank = build_bank(recipe, progress=progress)
    save_bank(bank, path)
    return bank
