"""Road-following tracks ``voila/Road-01-v0`` .. ``voila/Road-12-v0`` (tracks 1-2 train, 3-12 held out).

Rigs: ``car`` (the imitator, a 1.2 m bonnet camera) and ``truck`` (the demonstrator, a 2.8 m cab camera,
pitched further down): the viewpoint mismatch of the benchmark.
"""

from envs.registry import WorldInfo, register_rigs, register_world
from envs.road.tracks import N_TRACKS, split_of
from envs.scene.camera import Rig

ROAD_RIGS = {
    "car": Rig(name="car", height_m=1.2, pitch_deg=-5.0, fov_deg=70.0),
    "truck": Rig(name="truck", height_m=2.8, pitch_deg=-12.0, fov_deg=70.0),
}

register_rigs("road", ROAD_RIGS)
for _index in range(1, N_TRACKS + 1):
    register_world(WorldInfo(id=f"voila/Road-{_index:02d}-v0", domain="road", split=split_of(_index),
                             rigs=tuple(ROAD_RIGS), imitator_rig="car", demonstrator_rig="truck",
                             entry_point="envs.road.env:RoadEnv", kwargs={"track": _index},
                             max_episode_steps=200))
