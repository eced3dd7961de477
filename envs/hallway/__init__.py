"""Hallway patrol worlds (Karnan et al., ICRA 2022, Sec. V-B): training floor, perturbed, other floor.

Rigs: ``robot`` (the imitator: a Jackal's front camera at 0.24 m) and ``human`` (the demonstrator: a phone
held at 1.22 m while walking: wider field of view, slight downward tilt, seeded bob, sway and jitter).
The robot camera is tilted up 12 deg: level, it sees mostly carpet, which the phone sees from 1 m higher;
tilted, it sees the walls the phone sees too (measured with ``python -m algorithms.voila.diagnose
voila/Hallway-v0 --demo-rig human --rig robot --detector xfeat --resolution 128``: retrieval accuracy
0.68 at 3 deg, 0.88 at 12 deg; on-path beats 0.75 m offset on 90% vs 100% of frames).
"""

from envs.registry import WorldInfo, register_rigs, register_world
from envs.scene.camera import Rig

HALLWAY_RIGS = {
    "robot": Rig(name="robot", height_m=0.24, pitch_deg=12.0, fov_deg=70.0),
    "human": Rig(name="human", height_m=1.22, pitch_deg=-8.0, fov_deg=80.0, sway_m=0.03, bob_m=0.025,
                 jitter_deg=1.2, step_hz=1.8),
}

HALLWAY_WORLDS = (
    ("voila/Hallway-v0", "train", "train"),
    ("voila/Hallway-Perturbed-v0", "deploy", "perturbed"),
    ("voila/Hallway-OtherFloor-v0", "deploy", "other"),
)

register_rigs("hallway", HALLWAY_RIGS)
for _id, _split, _variant in HALLWAY_WORLDS:
    # a lap is about 180-200 expert steps; the limit leaves room for slower learners
    register_world(WorldInfo(id=_id, domain="hallway", split=_split, rigs=tuple(HALLWAY_RIGS),
                             imitator_rig="robot", demonstrator_rig="human",
                             entry_point="envs.hallway.env:HallwayEnv", kwargs={"variant": _variant},
                             max_episode_steps=400))
