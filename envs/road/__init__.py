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


# -- the camera-height sweep (benchmarks.experiment.suites "height-sweep") ----------------------------------------
def sweep_rig(height_m: float) -> Rig:
    """The demonstrator camera at ``height_m`` [m], pitched as the truck rig is relative to the car's.

    Pitch is linear in height through the two registered rigs, car (1.2 m, -5 deg) and truck (2.8 m,
    -12 deg): -4.375 deg per metre, so 1.2 m is the car's pose, 2.8 m the truck's, 4.4 m -19 deg. (Both
    rigs aim their optical axis at the road about 13-14 m ahead; the linear rule keeps that within 1 m up to
    4.4 m.) FOV is theirs (70 deg). Not registered as a named rig of the worlds: pass the Rig itself
    (``gymnasium.make(id, rig=sweep_rig(2.0))``, ``envs.demos.cached_demo(id, sweep_rig(2.0))``).
    """
    car, truck = ROAD_RIGS["car"], ROAD_RIGS["truck"]
    slope = (truck.pitch_deg - car.pitch_deg) / (truck.height_m - car.height_m)
    return Rig(name=f"height-{height_m:.1f}m", height_m=float(height_m),
               pitch_deg=round(car.pitch_deg + slope * (height_m - car.height_m), 6), fov_deg=car.fov_deg)
