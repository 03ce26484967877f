import gzip
import json
import math
from pathlib import Path

import numpy as np
import pytest

from acejax.tasks.episodes import EQA_CATEGORIES
from acejax.tasks.habitat import (position_from_habitat, position_to_habitat,
                                  yaw_from_habitat_quaternion, yaw_to_habitat_quaternion)
from acejax.tasks.loaders import EpisodeFileError, load_aeqa, load_goat_scene, load_ovon

# The reference files live in shared/ beside the checkout (CI lays a copy there too).
DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"
needs_data = pytest.mark.skipif(not DATA.exists(), reason="shared/data not found")


def test_position_conversion_is_a_rotation():
    p = np.array([[1.0, 2.0, 3.0], [-4.0, 0.5, 7.0]])
    q = position_from_habitat(p)
    np.testing.assert_allclose(q, [[1.0, -3.0, 2.0], [-4.0, -7.0, 0.5]])
    np.testing.assert_allclose(position_to_habitat(q), p, rtol=1e-6)
    m = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]])  # the map as a matrix
    assert np.isclose(np.linalg.det(m), 1.0)


def test_yaw_of_identity_looks_along_plus_y():
    # Habitat's agent looks along -z; -z maps to +y, i.e. yaw = pi/2.
    assert math.isclose(yaw_from_habitat_quaternion([0, 0, 0, 1]), math.pi / 2)
    assert math.isclose(yaw_from_habitat_quaternion([1, 0, 0, 0], order="wxyz"), math.pi / 2)


@pytest.mark.parametrize("yaw", [-3.0, -1.0, 0.0, 0.4, 2.9])
def test_yaw_round_trip(yaw):
    assert math.isclose(yaw_from_habitat_quaternion(yaw_to_habitat_quaternion(yaw)), yaw, abs_tol=1e-9)


@needs_data
@pytest.mark.parametrize("name,count", [("aeqa_questions-184.json", 184), ("aeqa_questions-41.json", 41)])
def test_reference_aeqa_files_parse(name, count):
    qs = load_aeqa(DATA / "aeqa" / name)
    assert len(qs) == count
    assert {q.category for q in qs} == set(EQA_CATEGORIES)
    for q in qs:
        assert q.question and q.answer and q.scene_id
        assert q.start_position.shape == (3,) and -math.pi <= q.start_yaw <= math.pi
    if count == 184:  # the counts data/README.md gives
        from collections import Counter
        c = Counter(q.category for q in qs)
        assert c["object localization"] == 35 and c["functional reasoning"] == 17
        assert len({q.scene_id for q in qs}) == 57


@needs_data
def test_reference_goat_file_parses():
    eps = load_goat_scene(DATA / "goat_bench" / "DYehNKdT76V.json")
    assert len(eps) == 10
    for ep in eps:
        assert 5 <= len(ep.goals) <= 10
        for g in ep.goals:
            assert g.view_points.ndim == 2 and g.view_points.shape[1] == 3 and len(g.view_points) > 0
            assert len(g.instance_ids) >= 1
            if g.goal_type == "description":
                assert g.description
            if g.goal_type == "image":
                assert g.image_pose is not None and g.image_hfov
    first = eps[0].goals[0]
    assert first.category == "microwave" and first.goal_type == "description"
    assert first.instance_ids == ("microwave_238",)
    # y-up start (-4.07741, 0.03651, -5.85685) → z-up (x, -z, y)
    np.testing.assert_allclose(eps[0].start_position, [-4.07741, 5.85685, 0.03651], rtol=1e-5)


def _ovon_file(tmp_path, episodes, goals, gz=True):
    data = {"episodes": episodes, "goals_by_category": goals}
    path = tmp_path / ("ep.json.gz" if gz else "ep.json")
    if gz:
        with gzip.open(path, "wt") as f:
            json.dump(data, f)
    else:
        path.write_text(json.dumps(data))
    return path


def test_ovon_gz_loads(tmp_path):
    goal = {"object_id": "chair_3", "object_category": "chair", "position": [1.0, 0.5, -2.0],
            "view_points": [{"agent_state": {"position": [1.5, 0.0, -2.0], "rotation": [0, 0, 0, 1]}}]}
    ep = {"episode_id": 7, "scene_id": "hm3d/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb",
          "start_position": [0.0, 0.0, 0.0], "start_rotation": [0, 0, 0, 1],
          "object_category": "chair", "info": {"geodesic_distance": 3.2}}
    eps = load_ovon(_ovon_file(tmp_path, [ep], {"TEEsavR23oF.basis.glb_chair": [goal]}))
    assert len(eps) == 1 and eps[0].episode_id == "7"
    g = eps[0].goals[0]
    np.testing.assert_allclose(g.view_points, [[1.5, 2.0, 0.0]])
    assert eps[0].info["geodesic_distance"] == 3.2


def test_malformed_files_name_file_and_field(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(EpisodeFileError, match="bad.json.*not valid JSON"):
        load_aeqa(bad)
    with pytest.raises(EpisodeFileError, match="no such file"):
        load_aeqa(tmp_path / "missing.json")
    bad.write_text(json.dumps([{"question": "q", "answer": "a", "category": "object recognition",
                                "question_id": "x", "episode_history": "s",
                                "position": [0, 0], "rotation": [1, 0, 0, 0]}]))
    with pytest.raises(EpisodeFileError, match=r"\[0\]\.position"):
        load_aeqa(bad)
    ep = {"episode_id": 1, "scene_id": "a/S.basis.glb", "start_position": [0, 0, 0],
          "start_rotation": [0, 0, 0, 1], "object_category": "sofa"}
    with pytest.raises(EpisodeFileError, match="no goals for category 'sofa'"):
        load_ovon(_ovon_file(tmp_path, [ep], {}, gz=False))
