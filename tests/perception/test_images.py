import cv2
import numpy as np
import pytest

from acejax.perception.errors import RequestError
from acejax.perception.images import (ImageRef, Overlay, draw_overlay, encode_jpeg,
                                      prompt_shape, resize_for_prompt)


def test_prompt_shape_keeps_aspect_with_long_side_360():
    assert prompt_shape(1280, 1280) == (360, 360)
    assert prompt_shape(128, 128) == (360, 360)
    assert prompt_shape(400, 200) == (360, 180)
    assert prompt_shape(100, 300, 90) == (30, 90)


def test_resize_for_prompt_sizes():
    assert resize_for_prompt(np.zeros((1280, 1280, 3), np.uint8)).shape == (360, 360, 3)
    assert resize_for_prompt(np.zeros((60, 40, 3), np.uint8)).shape == (360, 240, 3)


def test_image_ref_needs_exactly_one_source():
    px = np.zeros((4, 4, 3), np.uint8)
    with pytest.raises(RequestError):
        ImageRef()
    with pytest.raises(RequestError):
        ImageRef(px, render_key="k")
    with pytest.raises(RequestError):
        ImageRef(np.zeros((4, 4), np.uint8))
    with pytest.raises(RequestError):
        ImageRef(np.zeros((4, 4, 3), np.float32))
    with pytest.raises(RequestError):
        ImageRef(render_key="")


def test_digest_depends_on_pixels_and_shape_only():
    a = np.zeros((4, 6, 3), np.uint8)
    assert ImageRef(a).digest == ImageRef(a.copy(), caption="x").digest
    assert ImageRef(a).digest != ImageRef(a.reshape(6, 4, 3)).digest
    b = a.copy()
    b[0, 0, 0] = 1
    assert ImageRef(a).digest != ImageRef(b).digest
    assert ImageRef(render_key="pose:1").digest != ImageRef(render_key="pose:2").digest


def test_key_material_includes_caption_and_overlay():
    r = ImageRef(render_key="scene/pose7", caption="Snapshot 0", overlay=Overlay(grid=True))
    assert r.key_material() == {"render_key": "scene/pose7", "caption": "Snapshot 0",
                                "overlay": {"grid": True, "point": None, "box": None}}


def test_overlay_validation():
    with pytest.raises(RequestError):
        Overlay(point=(1.2, 0.5))
    with pytest.raises(RequestError):
        Overlay(box=(0.5, 0.5, 0.4, 0.9))


def test_draw_overlay_marks_the_grid_lines_and_leaves_input_untouched():
    img = np.full((360, 360, 3), 128, np.uint8)
    out = draw_overlay(img, Overlay(grid=True))
    assert (img == 128).all()
    assert not (out[:, 120] == 128).all()  # vertical line at one third
    assert not (out[240, :] == 128).all()  # horizontal line at two thirds
    np.testing.assert_array_equal(draw_overlay(img, Overlay()), img)


def test_draw_overlay_point_lands_at_eq12_pixel():
    img = np.zeros((101, 201, 3), np.uint8)
    out = draw_overlay(img, Overlay(point=(0.25, 0.5)))
    # Eq. 12: (0.25 * 200, 0.5 * 100) = (50, 50): the marker's centre is coloured.
    assert out[50, 50].any()
    assert not out[50, 150].any()


def test_encode_jpeg_round_trip_keeps_rgb_order():
    img = np.zeros((32, 32, 3), np.uint8)
    img[..., 0] = 250  # red
    dec = cv2.imdecode(np.frombuffer(encode_jpeg(img), np.uint8), cv2.IMREAD_COLOR)
    assert dec.shape == (32, 32, 3)
    assert dec[..., 2].mean() > 200 and dec[..., 0].mean() < 30  # BGR on disk
