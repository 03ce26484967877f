import numpy as np
import pytest

from acejax.config import PLACE_TYPES
from acejax.perception import answers as A
from acejax.perception.errors import RequestError
from acejax.perception.queue import Response


def resp(kind, value, reliable=True):
    return Response(kind, value, reliable, "backend" if reliable else "fallback", "k")


def test_scores_and_reliable_mask():
    rs = [resp("task_cue", {"score": 0.25}), resp("task_cue", {"score": 0.0}, False)]
    np.testing.assert_array_equal(A.scores(rs), np.array([0.25, 0.0], np.float32))
    np.testing.assert_array_equal(A.reliable(rs), [True, False])
    with pytest.raises(RequestError):
        A.scores([resp("place_type", {"place": "kitchen"})])


def test_place_indices_follow_config_order():
    rs = [resp("place_type", {"place": "kitchen"}), resp("place_type", {"place": "unknown"})]
    np.testing.assert_array_equal(A.place_indices(rs),
                                  [PLACE_TYPES.index("kitchen"), PLACE_TYPES.index("unknown")])


def test_visual_points_to_image_coordinates():
    rs = [resp("visual_point", {"found": True, "cell": 5, "point": [0.5, 0.25]}),
          resp("visual_point", {"found": False, "cell": None, "point": None}),
          resp("point_verify", {"verified": True, "image": 2, "cell": 0, "point": [0.0, 1.0]})]
    found, cell, uv, image = A.visual_points(rs)
    np.testing.assert_array_equal(found, [True, False, True])
    np.testing.assert_array_equal(cell, [5, -1, 0])
    np.testing.assert_allclose(uv[0], [2.5 / 3, 1.25 / 3], rtol=1e-6)
    assert np.isnan(uv[1]).all()
    np.testing.assert_allclose(uv[2], [0.0, 1 / 3], rtol=1e-6)
    np.testing.assert_array_equal(image, [0, -1, 2])


def test_bbox_points():
    found, box, uv = A.bbox_points([resp("bbox_localize", {"found": True,
                                                          "bbox": [0.2, 0.4, 0.6, 0.8]}),
                                    resp("bbox_localize", {"found": False, "bbox": None})])
    np.testing.assert_array_equal(found, [True, False])
    np.testing.assert_allclose(uv[0], [0.4, 0.6], rtol=1e-6)
    assert np.isnan(box[1]).all()
