"""Loaders for the real benchmark files: A-EQA question JSON, GOAT-Bench scene JSON and
HM3D-OVON episode JSON(.gz). Habitat's y-up frame is converted on load (acejax.tasks.habitat).

Every malformed file raises :class:`EpisodeFileError` naming the file and the JSON field.
Goal categories are read in the vocabulary's names
(:func:`acejax.world.category_names.canonical_category`: "couch" is a sofa), as the scan's own
annotations are, so an episode and its scene name an instance alike; the raw name still keys
the file's goal tables.
"""

from __future__ import annotations

import gzip
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from acejax.tasks.episodes import EQA_CATEGORIES, GOAL_TYPES, EQAQuestion, Goal, NavEpisode
from acejax.tasks.habitat import position_from_habitat, yaw_from_habitat_quaternion
from acejax.world.category_names import canonical_category


class EpisodeFileError(ValueError):
    """A benchmark file cannot be read or has a malformed field."""

    def __init__(self, path, field: str, why: str):
        super().__init__(f"{path}: {field}: {why}")
        self.path, self.field = str(path), field


def read_json(path) -> Any:
    """Parse a .json or .json.gz file, with a clear error for a missing or broken file."""
    path = Path(path)
    try:
        opener = gzip.open if path.suffix == ".gz" else open
        with opener(path, "rt", encoding="utf-8") as f:
            return json.load(f)
    except FileNotFoundError:
        raise EpisodeFileError(path, "<file>", "no such file") from None
    except (OSError, EOFError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise EpisodeFileError(path, "<file>", f"not valid JSON ({e})") from None


class _Fields:
    """Typed access to one JSON object, with errors that name the field path."""

    def __init__(self, path, obj, where: str):
        if not isinstance(obj, dict):
            raise EpisodeFileError(path, where, f"expected an object, got {type(obj).__name__}")
        self.path, self.obj, self.where = path, obj, where

    def _err(self, key, why):
        return EpisodeFileError(self.path, f"{self.where}.{key}", why)

    def get(self, key, kind, default=...):
        if key not in self.obj or self.obj[key] is None:
            if default is ...:
                raise self._err(key, "missing")
            return default
        value = self.obj[key]
        if kind is float and isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        if not isinstance(value, kind):
            raise self._err(key, f"expected {getattr(kind, '__name__', kind)}, got {type(value).__name__}")
        return value

    def vec(self, key, n: int, default=...) -> np.ndarray | None:
        value = self.get(key, list, default)
        if value is None:
            return None
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise self._err(key, "expected a list of numbers") from None
        if arr.shape != (n,) or not np.all(np.isfinite(arr)):
            raise self._err(key, f"expected {n} finite numbers, got {value!r}")
        return arr

    def sub(self, key) -> "_Fields":
        return _Fields(self.path, self.get(key, dict), f"{self.where}.{key}")


def load_aeqa(path) -> list[EQAQuestion]:
    """A-EQA questions (OpenEQA as distributed with 3D-Mem): a JSON list of question objects
    with question, answer, category, question_id, episode_history (scene), position (Habitat
    y-up) and rotation (quaternion [w, x, y, z])."""
    data = read_json(path)
    if not isinstance(data, list):
        raise EpisodeFileError(path, "<root>", "expected a list of questions")
    out = []
    for i, raw in enumerate(data):
        f = _Fields(path, raw, f"[{i}]")
        category = f.get("category", str)
        if category not in EQA_CATEGORIES:
            raise f._err("category", f"unknown category {category!r}; known: {EQA_CATEGORIES}")
        try:
            yaw = yaw_from_habitat_quaternion(f.vec("rotation", 4), order="wxyz")
        except ValueError as e:
            raise f._err("rotation", str(e)) from None
        extra = f.get("extra_answers", list, [])
        out.append(EQAQuestion(
            question_id=f.get("question_id", str),
            scene_id=f.get("episode_history", str),
            question=f.get("question", str),
            answer=f.get("answer", str),
            category=category,
            start_position=position_from_habitat(f.vec("position", 3)),
            start_yaw=yaw,
            extra_answers=tuple(str(a) for a in extra),
        ))
    return out


def _view_points(f: _Fields) -> np.ndarray:
    vps = f.get("view_points", list, [])
    pts = []
    for j, vp in enumerate(vps):
        state = _Fields(f.path, vp, f"{f.where}.view_points[{j}]").sub("agent_state")
        pts.append(state.vec("position", 3))
    return position_from_habitat(np.asarray(pts, np.float64).reshape(-1, 3))


def _scene_key(scene_id: str) -> str:
    return os.path.basename(scene_id)


def _goal_objects(path, goals_by_key: dict, scene_key: str, category: str, where: str):
    entries = goals_by_key.get(f"{scene_key}_{category}")
    if entries is None:
        raise EpisodeFileError(path, where, f"no goals for category {category!r} in scene {scene_key}")
    objs = []
    for j, g in enumerate(entries):
        objs.append(_Fields(path, g, f"goals[{scene_key}_{category}][{j}]"))
    return objs


def _make_goal(category, goal_type, objs: list[_Fields], description="", image=None) -> Goal:
    """A Goal named by ``category`` in the vocabulary's names (the file's raw name keys only
    its goal tables)."""
    positions = np.stack([position_from_habitat(o.vec("position", 3)) for o in objs])
    view_points = np.concatenate([_view_points(o) for o in objs]) if objs else np.zeros((0, 3))
    image_pose = image_hfov = None
    if image is not None:
        pos = position_from_habitat(image.vec("position", 3))
        yaw = yaw_from_habitat_quaternion(image.vec("rotation", 4), order="xyzw")
        image_pose = (tuple(float(v) for v in pos), yaw)
        image_hfov = image.get("hfov", float, None)
    return Goal(category=canonical_category(category), goal_type=goal_type,
                instance_ids=tuple(o.get("object_id", str) for o in objs),
                positions=positions.astype(np.float32), view_points=view_points.astype(np.float32),
                description=description, image_pose=image_pose, image_hfov=image_hfov)


def load_goat_scene(path) -> list[NavEpisode]:
    """A GOAT-Bench scene file: {"episodes": [...], "goals": {"<scene>.basis.glb_<cat>": [...]}}.

    Each task is [category, goal_type, instance_id | null, (image index)]: an "object" task is
    satisfied by any instance of the category, "description" and "image" tasks by the one named.
    """
    return parse_goat_scene(read_json(path), path)


def parse_goat_scene(data, path="<memory>") -> list[NavEpisode]:
    """:func:`load_goat_scene` on already-parsed JSON; ``path`` names the source in errors."""
    root = _Fields(path, data, "<root>")
    goals_by_key = root.get("goals", dict)
    episodes = []
    for i, raw in enumerate(root.get("episodes", list)):
        f = _Fields(path, raw, f"episodes[{i}]")
        scene_key = _scene_key(f.get("scene_id", str))
        goals = []
        for k, task in enumerate(f.get("tasks", list)):
            where = f"episodes[{i}].tasks[{k}]"
            if not isinstance(task, list) or len(task) < 3:
                raise EpisodeFileError(path, where, "expected [category, goal_type, instance_id, ...]")
            category, goal_type, inst = task[0], task[1], task[2]
            if goal_type not in GOAL_TYPES:
                raise EpisodeFileError(path, where, f"unknown goal type {goal_type!r}")
            objs = _goal_objects(path, goals_by_key, scene_key, category, where)
            if goal_type == "object":
                goals.append(_make_goal(category, goal_type, objs))
                continue
            chosen = [o for o in objs if o.obj.get("object_id") == inst]
            if not chosen:
                raise EpisodeFileError(path, where, f"instance {inst!r} not among the goals of {category!r}")
            obj = chosen[0]
            if goal_type == "description":
                goals.append(_make_goal(category, goal_type, [obj], description=obj.get("lang_desc", str)))
            else:
                if len(task) < 4 or not isinstance(task[3], int):
                    raise EpisodeFileError(path, where, "image task needs an integer image index")
                images = obj.get("image_goals", list)
                if not 0 <= task[3] < len(images):
                    raise EpisodeFileError(path, where, f"image index {task[3]} out of range ({len(images)} images)")
                image = _Fields(path, images[task[3]], f"{obj.where}.image_goals[{task[3]}]")
                goals.append(_make_goal(category, goal_type, [obj], image=image))
        episodes.append(NavEpisode(
            episode_id=str(f.get("episode_id", (int, str))),
            scene_id=scene_key,
            start_position=position_from_habitat(f.vec("start_position", 3)),
            start_yaw=yaw_from_habitat_quaternion(f.vec("start_rotation", 4), order="xyzw"),
            goals=tuple(goals),
        ))
    return episodes


def load_ovon(path) -> list[NavEpisode]:
    """An HM3D-OVON episode file (.json or .json.gz, Habitat ObjectNav layout): {"episodes":
    [{episode_id, scene_id, start_position, start_rotation, object_category, info}],
    "goals_by_category": {"<scene>.basis.glb_<cat>": [goal objects with view_points]}}."""
    return parse_ovon(read_json(path), path)


def parse_ovon(data, path="<memory>") -> list[NavEpisode]:
    """:func:`load_ovon` on already-parsed JSON; ``path`` names the source in errors."""
    root = _Fields(path, data, "<root>")
    goals_by_key = root.get("goals_by_category", dict)
    episodes = []
    for i, raw in enumerate(root.get("episodes", list)):
        f = _Fields(path, raw, f"episodes[{i}]")
        scene_key = _scene_key(f.get("scene_id", str))
        category = f.get("object_category", str)
        objs = _goal_objects(path, goals_by_key, scene_key, category, f"episodes[{i}].object_category")
        info = f.get("info", dict, {})
        episodes.append(NavEpisode(
            episode_id=str(f.get("episode_id", (int, str))),
            scene_id=scene_key,
            start_position=position_from_habitat(f.vec("start_position", 3)),
            start_yaw=yaw_from_habitat_quaternion(f.vec("start_rotation", 4), order="xyzw"),
            goals=(_make_goal(category, "object", objs),),
            info=dict(info),
        ))
    return episodes
