"""The experiment's one config: every algorithm's section plus evaluation, demonstrations and seeds.

Precedence: code defaults < profile (benchmarks/experiment/profiles.py) < ``--set key=value``. The
resolved config is saved with every cell (``runs/<cell>/config.json``) and with the run
(``experiment.json``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json

from algorithms.common.rae import RAEConfig
from algorithms.gaifo.config import GaifoConfig
from algorithms.voila.config import VoilaConfig
from core.config import Config, added_later, require

EVAL_SPAWNS = ("common", "per-seed")
EVAL_ACTIONS = ("deterministic", "stochastic")


@dataclasses.dataclass
class EvalConfig(Config):
    """Evaluation rollouts of every trained policy and reference on every world of a suite."""

    episodes_per_world: int = 5
    """Episodes per world, each from a randomised spawn (paper: averages of five trials)."""
    max_steps: int = 0
    """Cap on one evaluation episode [steps]; 0 = the world's own time limit."""
    spawns: str = added_later("per-seed")
    """Where evaluation episodes start: ``common`` = one fixed list of spawns per world for every cell of the
    suite, whatever its training seed, so every entry and seed meets the same episodes and differences between
    entries pair by construction; ``per-seed`` = spawns drawn from the training seed and the world (the
    protocol of the results made before ``common`` existed: entries of one seed shared spawns, seeds did not)."""

    actions: str = added_later("deterministic")
    """How a learned policy acts in evaluation: ``deterministic`` (its mean action, the default) or
    ``stochastic`` (actions sampled from its distribution, as it acted while training)."""

    def validate(self) -> None:
        require(self.actions in EVAL_ACTIONS, f"eval.actions must be one of {EVAL_ACTIONS}, got {self.actions!r}")
        require(self.episodes_per_world >= 1,
                f"eval.episodes_per_world must be >= 1, got {self.episodes_per_world}")
        require(self.max_steps >= 0, f"eval.max_steps must be >= 0 (0 = the world's limit), got {self.max_steps}")
        require(self.spawns in EVAL_SPAWNS, f"eval.spawns must be one of {EVAL_SPAWNS}, got {self.spawns!r}")


@dataclasses.dataclass
class DemoConfig(Config):
    """The demonstration videos (one expert episode per training world, frames only)."""

    resolution_px: int = 128
    """Square size of the recorded demonstration frames [px]."""
    seed: int = 0
    """Seed of the demonstrator's episode (its spawn)."""
    frames_per_step: int = 2
    """Demonstration frames per imitator control step: the camera films this much faster than the robot acts
    (a phone at 30 fps, a robot at 4-7 Hz); the video's fps and its sidecar record it. At 1 the paper's
    window (the next three frames, advancing every step) drifts ahead of the imitator under any noise
    (python -m algorithms.voila.diagnose ... --frames-per-step 1 vs 2; README diagnostics table)."""

    run_up_m: float = 6.0
    """Road worlds: the recording starts this far before the imitators' spawn area, centred and aligned in
    the lane (a clip already rolling), so every spawn has demo views from just behind it; 0 = the seeded
    spawn. The hallway patrol starts at its start (0 applied; the sidecar says so)."""

    def validate(self) -> None:
        require(16 <= self.resolution_px <= 2048, f"demo.resolution_px must be in 16..2048, got {self.resolution_px}")
        require(0.0 <= self.run_up_m <= 8.0, f"demo.run_up_m must be in 0..8 m, got {self.run_up_m}")
        require(1 <= self.frames_per_step <= 8, f"demo.frames_per_step must be in 1..8, got {self.frames_per_step}")


@dataclasses.dataclass
class ExperimentConfig(Config):
    """Everything a suite run depends on besides the suite itself."""

    rae: RAEConfig = dataclasses.field(default_factory=RAEConfig)
    """The shared representation (one RAE per run, used by VOILA and GAIfO alike)."""
    voila: VoilaConfig = dataclasses.field(default_factory=VoilaConfig)
    """VOILA: keypoint reward + SAC."""
    gaifo: GaifoConfig = dataclasses.field(default_factory=GaifoConfig)
    """GAIfO: transition discriminator + PPO (paper: 10x VOILA's environment steps)."""
    eval: EvalConfig = dataclasses.field(default_factory=EvalConfig)
    """Evaluation rollouts."""
    demo: DemoConfig = dataclasses.field(default_factory=DemoConfig)
    """Demonstration recording."""
    seeds: int = 5
    """Training seeds per (algorithm, condition): cells use seeds 0..seeds-1."""
    rae_seed: int = 0
    """Seed of the shared RAE (frames collected and trained once per run, before cells start)."""
    encoder_per_seed: bool = added_later(False)
    """True: training seed s of every encoder-using entry reads the shared RAE drawn with seed ``rae_seed + s``
    (one draw per seed, shared by every entry of that seed), so intervals over seeds include the encoder's
    variance while entries of one seed still compare on the same latent. False: one draw (``rae_seed``) for
    the whole suite (the protocol of the results made before this option existed)."""
    encoder_probe_frames: int = added_later(0)
    """Frames per world on which each encoder draw is measured before any cell reads it (reconstruction
    error and pose probes, :mod:`benchmarks.diagnostics.encoder_quality`; recorded in ``encoders.csv``); 0 = not measured."""
    encoder_gate_min_r2: float = added_later(0.0)
    """The pose-probe gate: a draw whose held-out lateral-offset probe (:data:`benchmarks.diagnostics.encoder_quality.GATE_PROBE`)
    is below this R^2 is redrawn with the next seed, up to ``encoder_gate_tries`` draws, every draw tried
    recorded (``encoders.csv``, cell meta). 0 = no gate. Needs ``encoder_probe_frames``."""
    encoder_gate_tries: int = added_later(3)
    """Draws the gate may try per RAE seed (the first included)."""
    torch_threads: int = 1
    """Torch threads per cell. Never derived from ``--workers``: float sums depend on the thread count, so
    results would depend on the worker count; a different value is a different config hash (folder)."""

    def validate(self) -> None:
        require(self.seeds >= 1, f"seeds must be >= 1, got {self.seeds}")
        require(self.encoder_probe_frames >= 0,
                f"encoder_probe_frames must be >= 0 (0 = not measured), got {self.encoder_probe_frames}")
        require(0.0 <= self.encoder_gate_min_r2 < 1.0,
                f"encoder_gate_min_r2 must be in [0, 1) (an R^2; 0 = no gate), got {self.encoder_gate_min_r2}")
        require(self.encoder_gate_tries >= 1, f"encoder_gate_tries must be >= 1, got {self.encoder_gate_tries}")
        require(not self.encoder_gate_min_r2 or self.encoder_probe_frames > 0,
                "encoder_gate_min_r2 needs the probes: set encoder_probe_frames > 0 (e.g. 300) as well")
        require(self.torch_threads >= 1, f"torch_threads must be >= 1 (threads per cell), got {self.torch_threads}")

    def encoder_seed(self, seed: int) -> int:
        """The seed of the RAE draw that training seed ``seed``'s cells read (see ``encoder_per_seed``)."""
        return self.rae_seed + seed if self.encoder_per_seed else self.rae_seed

    def content_hash(self) -> str:
        """Hash of everything but ``seeds`` (more seeds extend a run; anything else is another run) and the
        options added later that hold their old behaviour (:func:`core.config.added_later`)."""
        data = self.hash_dict()
        data.pop("seeds")
        return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:16]

