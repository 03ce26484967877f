import math
from fractions import Fraction

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from acejax.config import CameraConfig
from acejax.render import camera
from acejax.render.box import render_boxes
from acejax.render.renderer import panorama_poses, render_panorama
from acejax.render.types import pack_scenes

from .scenes import POSES, two_rooms

CAM = CameraConfig(width=24, height=20, views=4)


def test_panorama_poses_spread_yaws_from_the_agent_yaw():
    T = np.asarray(panorama_poses(jnp.asarray(POSES[:2]), CAM))
    assert T.shape == (2, 4, 4, 4)
    for b in range(2):
        for v in range(4):
            fwd = T[b, v, :3, 2]  # optical axis in the world
            yaw = math.atan2(fwd[1], fwd[0])
            want = POSES[b, 2] + v * math.pi / 2
            assert abs(math.remainder(yaw - want, 2 * math.pi)) < 1e-5
            assert math.degrees(math.asin(fwd[2])) == pytest.approx(CAM.tilt_deg, abs=1e-4)
            np.testing.assert_allclose(T[b, v, :3, 3], [*POSES[b, :2], CAM.height_m], atol=1e-6)
    yaw0 = np.asarray(panorama_poses(jnp.asarray(POSES[:2, :2]), CAM))[:, 0, :3, 2]
    np.testing.assert_allclose(yaw0[:, 1], 0.0, atol=1e-7)  # [B, 2] poses face +x


def _round_f32(x: Fraction) -> np.float32:
    """The float32 nearest the rational x (ties to even)."""
    f = np.float32(float(x))
    near = [np.nextafter(f, np.float32(-np.inf)), f, np.nextafter(f, np.float32(np.inf))]
    return min(near, key=lambda v: (abs(Fraction(float(v)) - x), int(v.view(np.uint32)) & 1))


@pytest.mark.parametrize("views", [4, 6])
def test_panorama_yaws_round_once_the_same_in_every_program(views):
    """yaw + k·c (c = 2π/V in f32) rounded once, as an FMA gives it, and the same bits whether
    the yaws are computed alone, at another batch size or fused into a larger program (where
    XLA could otherwise contract k·c + yaw into an FMA or not)."""
    yaw = np.random.default_rng(3).uniform(-np.pi, np.pi, 300).astype(np.float32)
    c = Fraction(float(np.float32(2 * math.pi / views)))
    want = np.array([[_round_f32(Fraction(float(y)) + k * c) for k in range(views)]
                     for y in yaw], np.float32)
    alone = np.asarray(jax.jit(lambda y: camera.panorama_yaws(y, views))(yaw))
    one = np.stack([np.asarray(jax.jit(lambda y: camera.panorama_yaws(y, views))(yaw[i:i + 1]))[0]
                    for i in range(5)])
    fused = jax.jit(lambda y: jnp.cos(camera.panorama_yaws(y * 1.0, views)) * 0.0
                    + camera.panorama_yaws(y, views))
    np.testing.assert_array_equal(alone, want)
    np.testing.assert_array_equal(one, want[:5])
    np.testing.assert_array_equal(np.asarray(fused(yaw)), want)


def test_render_panorama_is_the_renderer_at_the_panorama_poses():
    scene = pack_scenes([two_rooms()])
    obs = render_panorama(render_boxes, scene, jnp.asarray(POSES[:2]), CAM)
    T = panorama_poses(jnp.asarray(POSES[:2]), CAM)
    direct = render_boxes(scene, jnp.zeros(2, jnp.int32), T, camera.camera_intrinsics(CAM),
                          CAM.width, CAM.height)
    assert obs.depth.shape == (2, 4, 20, 24)
    np.testing.assert_array_equal(obs.depth, direct.depth)
    np.testing.assert_array_equal(obs.instance, direct.instance)
    with pytest.raises(ValueError, match="scene_idx"):
        render_panorama(render_boxes, pack_scenes([two_rooms(), two_rooms()]),
                        jnp.asarray(POSES[:2]), CAM)
    with pytest.raises(ValueError, match="poses_xy_yaw"):
        render_panorama(render_boxes, scene, jnp.zeros((2, 4)), CAM)


def test_renderers_name_the_argument_with_a_bad_shape():
    scene = pack_scenes([two_rooms()])
    T = panorama_poses(jnp.asarray(POSES[:2]), CAM)
    K = camera.camera_intrinsics(CAM)
    idx = jnp.zeros(2, jnp.int32)
    with pytest.raises(ValueError, match="T_c2w"):
        render_boxes(scene, idx, T[:, 0], K, 24, 20)
    with pytest.raises(ValueError, match="scene_idx"):
        render_boxes(scene, jnp.zeros(3, jnp.int32), T, K, 24, 20)
    with pytest.raises(ValueError, match="K"):
        render_boxes(scene, idx, T, K[None], 24, 20)
