import numpy as np
import pytest

from envs import registry
from envs.scene import camera


def _road_fraction(env, rig_name, pose, resolution=48):
    """Share of pixels showing the road surface, from pybullet's segmentation mask."""
    base = env.unwrapped
    rig = registry.get_rig(base.world_id, rig_name)
    road_ids = [body for body, prim_tag in zip(base.bodies, _tags(base), strict=True) if prim_tag == "road"]
    view = camera.view_matrix(*pose, rig)
    seg = camera.segmentation(base.client_id, view, rig, resolution)
    return float(np.isin(seg, road_ids).mean()), seg


def _tags(base):
    return [prim.tag for prim in base._scene()[0]]


def test_two_rigs_frames_of_one_pose_differ(road_env):
    road_env.reset(seed=0)
    base = road_env.unwrapped
    pose = (30.0, base.track.ego_lane_y_m, 0.0)
    car, truck = base.render_pose(pose, 48, "car"), base.render_pose(pose, 48, "truck")
    assert car.shape == truck.shape == (48, 48, 3)
    assert np.abs(car.astype(int) - truck.astype(int)).mean() > 10.0
    # an explicit rig is accepted too, and the same rig at the same pose renders the same frame
    np.testing.assert_array_equal(base.render_pose(pose, 48, "car"), car)
    custom = base.render_pose(pose, 48, {"name": "low", "height_m": 0.5, "pitch_deg": 0.0, "fov_deg": 70.0})
    assert not np.array_equal(custom, car)


@pytest.mark.parametrize("x_m", [20.0, 55.0])
def test_higher_rig_sees_more_road(road_env, x_m):
    road_env.reset(seed=0)
    base = road_env.unwrapped
    pose = (x_m, base.track.ego_lane_y_m, 0.0)
    car_fraction, _ = _road_fraction(road_env, "car", pose)
    truck_fraction, _ = _road_fraction(road_env, "truck", pose)
    assert 0.05 < car_fraction < truck_fraction


def test_frames_have_keypoint_texture(road_env):
    """The street must give a keypoint detector something to find at 84 px (not flat colour)."""
    import cv2

    road_env.reset(seed=0)
    frame = road_env.unwrapped.render_pose((30.0, road_env.unwrapped.track.ego_lane_y_m, 0.0), 84, "car")
    keypoints = cv2.SIFT_create().detect(cv2.cvtColor(frame, cv2.COLOR_RGB2GRAY), None)
    assert len(keypoints) >= 15


def test_road_rejects_lidar_and_bad_resolution():
    import gymnasium

    with pytest.raises(ValueError, match="lidar=True is not supported on road"):
        gymnasium.make("voila/Road-01-v0", lidar=True)
    with pytest.raises(ValueError, match="resolution"):
        gymnasium.make("voila/Road-01-v0", resolution=3)


def test_handheld_motion_is_seeded():
    rig = camera.Rig(name="walker", height_m=1.2, sway_m=0.05, bob_m=0.03, jitter_deg=1.0)
    assert rig.motion(0.7, seed=1) == rig.motion(0.7, seed=1)
    assert rig.motion(0.7, seed=1) != rig.motion(0.7, seed=2)
    assert camera.Rig(name="rigid").motion(0.7, seed=1) == (0.0, 0.0, 0.0, 0.0)
