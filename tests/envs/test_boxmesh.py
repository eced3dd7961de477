import numpy as np
import pytest

from envs.scene import boxmesh, builder, camera
from envs.scene.builder import Prim
from envs.scene.textures import TextureSpec


def _triangles(vertices, indices):
    return vertices[np.asarray(indices).reshape(-1, 3)]  # [T, 3 corners, 3]


def _winding_signs(mesh):
    """Sign of (winding normal . face normal) per triangle."""
    vertices, normals, _, indices = mesh
    corners = np.asarray(indices).reshape(-1, 3)
    tris = vertices[corners]
    winding = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    return np.sign(np.einsum("ij,ij->i", winding, normals[corners[:, 0]]))


def test_untiled_box_is_six_whole_image_faces():
    """Without tiling: two triangles per face, wound outward, each face's UVs the whole (inset) image, so a
    hallway wall shows its whole texture upright (the +x face written out by hand)."""
    hx, hy, hz = 2.0, 0.5, 0.3
    vertices, normals, uvs, indices = boxmesh.box_mesh((hx, hy, hz))
    assert vertices.shape == (24, 3) and len(indices) == 36
    lo, hi = 0.004, 0.996
    np.testing.assert_allclose(_triangles(vertices, indices)[:2], [
        [(hx, hy, -hz), (hx, -hy, hz), (hx, -hy, -hz)],
        [(hx, hy, -hz), (hx, hy, hz), (hx, -hy, hz)]])
    np.testing.assert_allclose(_triangles(uvs, indices)[:2], [[(hi, lo), (lo, hi), (lo, lo)], [(hi, lo), (hi, hi), (lo, hi)]])
    np.testing.assert_allclose(normals[:4], [(1.0, 0.0, 0.0)] * 4)
    for face in range(6):
        face_uvs = uvs[4 * face: 4 * face + 4]
        np.testing.assert_allclose(sorted(map(tuple, face_uvs)), [(lo, lo), (lo, hi), (hi, lo), (hi, hi)])
    assert set(_winding_signs((vertices, normals, uvs, indices))) == {1.0}


def test_tiles_cover_the_box_with_short_edges_and_outward_winding():
    half = np.array([3.0, 0.5, 0.2])
    vertices, normals, uvs, indices = boxmesh.box_mesh(half, max_edge_m=0.7)
    tris = _triangles(vertices, indices)
    area = 0.5 * np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1)
    hx, hy, hz = 2 * half
    np.testing.assert_allclose(area.sum(), 2 * (hx * hy + hx * hz + hy * hz))  # no gaps, no overlaps
    edges = np.linalg.norm(tris - np.roll(tris, 1, axis=1), axis=2)
    assert edges.max() <= 0.7 * np.sqrt(2) + 1e-9  # quad sides <= 0.7 m, diagonals <= sqrt(2) of that
    assert np.allclose(np.abs(vertices / half).max(axis=1), 1.0)  # every vertex on the surface
    # every tile wound like the untiled faces (all outward, the side TinyRenderer draws)
    reference = set(_winding_signs(boxmesh.box_mesh(half)))
    assert len(reference) == 1 and set(_winding_signs((vertices, normals, uvs, indices))) == reference
    assert uvs.min() == pytest.approx(0.004) and uvs.max() == pytest.approx(0.996)


def test_tile_uvs_are_the_face_s_own_uvs_at_each_point():
    """A tile shows its part of the image: UVs are the whole face's affine map evaluated at the vertex."""
    half = (1.5, 0.4, 0.25)
    vertices, normals, uvs, _ = boxmesh.box_mesh(half, max_edge_m=0.3)
    corner_uvs = boxmesh.FACE_UVS
    for corners, normal in boxmesh.box_faces(*half):
        on_face = np.all(np.isclose(normals, normal), axis=1)
        along, up = corners[1] - corners[0], corners[3] - corners[0]
        s = (vertices[on_face] - corners[0]) @ along / (along @ along)
        t = (vertices[on_face] - corners[0]) @ up / (up @ up)
        expected = (corner_uvs[0] + s[:, None] * (corner_uvs[1] - corner_uvs[0])
                    + t[:, None] * (corner_uvs[3] - corner_uvs[0]))
        assert on_face.sum() > 4  # the face was tiled
        np.testing.assert_allclose(uvs[on_face], expected, atol=1e-12)


def test_bottom_face_left_out_on_request_and_bad_edge_rejected():
    vertices, normals, _, indices = boxmesh.box_mesh((1.0, 1.0, 1.0), bottom=False)
    assert len(indices) == 5 * 6 and not np.any(normals[:, 2] < 0)
    with pytest.raises(ValueError, match="max_edge_m"):
        boxmesh.box_mesh((1.0, 1.0, 1.0), max_edge_m=0.0)


def test_tiled_scene_renders_the_same_picture_as_whole_faces():
    from envs.hallway import meshes

    prims = [Prim("box", (6.0, 0.0, -0.05), (8.0, 3.0, 0.05), texture=TextureSpec("asphalt", 3, 64), solid=False),
             Prim("box", (9.0, 2.5, 1.0), (1.0, 0.3, 1.0), yaw_rad=0.4, texture=TextureSpec("poster", 4, 64)),
             Prim("box", (7.0, -2.0, 0.3), (4.0, 0.1, 0.3), rgba=(0.6, 0.6, 0.6, 1.0)),
             Prim("box", (8.0, -1.0, 1.6), (0.5, 0.05, 0.3), rgba=(0.2, 0.4, 0.8, 1.0))]  # off the ground: bottom kept
    rig = camera.Rig(name="t", height_m=1.2, pitch_deg=-8.0, fov_deg=70.0)
    view = camera.view_matrix(0.0, 0.0, 0.0, rig)
    lighting = camera.Lighting(shadows=False)
    frames = []
    for build in (meshes.build_scene, lambda c, p: boxmesh.build_scene(c, p, max_edge_m=2.0)):
        client = builder.new_client()
        try:
            bodies = build(client, prims)
            frames.append(camera.render(client, view, rig, 64, lighting))
        finally:
            builder.close_client(client)
        assert len(bodies) == len(prims)
    diff = np.abs(frames[0].astype(int) - frames[1].astype(int)).max(axis=-1)
    assert frames[0].std() > 10  # the scene is in view (not a blank frame)
    # only pixels on a tile seam may differ, by a neighbouring texel (UV rounding), never a hole to the sky
    assert (diff > 0).mean() < 0.01 and diff.max() < 64
