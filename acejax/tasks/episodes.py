"""Episode types shared by the three tasks (host-side records).

Positions are world z-up metres (Habitat's y-up files are converted by the loaders); a goal's
view points are the positions from which success is judged (within 1.0 m, paper §V-A).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# A-EQA's seven question categories (OpenEQA), in the order of the paper's reference files.
EQA_CATEGORIES = (
    "object recognition",
    "attribute recognition",
    "object state recognition",
    "object localization",
    "spatial understanding",
    "functional reasoning",
    "world knowledge",
)
GOAL_TYPES = ("object", "description", "image")


@dataclass(frozen=True)
class Goal:
    """One navigation goal (an OVON episode has one, a GOAT episode a sequence of 5-10).

    category:     target object category.
    goal_type:    "object" (any instance of the category), "description" (one instance by a
                  language description) or "image" (one instance shown in a goal image).
    instance_ids: scene instances that satisfy the goal (object ids as the scene names them).
    positions:    [N, 3] world positions of those instances.
    view_points:  [P, 3] world positions from which the goal counts as reached.
    description:  language description (description goals).
    image_pose:   (position [3], yaw) of the camera that took the goal image (image goals).
    image_hfov:   horizontal field of view of the goal image, degrees.
    """

    category: str
    goal_type: str
    instance_ids: tuple[str, ...]
    positions: np.ndarray
    view_points: np.ndarray
    description: str = ""
    image_pose: tuple[tuple[float, float, float], float] | None = None
    image_hfov: float | None = None


@dataclass(frozen=True)
class NavEpisode:
    """A single-goal (OVON-like, one goal) or multi-goal (GOAT-like) navigation episode."""

    episode_id: str
    scene_id: str
    start_position: np.ndarray  # [3]
    start_yaw: float
    goals: tuple[Goal, ...]
    info: dict = field(default_factory=dict)


@dataclass(frozen=True)
class EQAQuestion:
    """An answer-oriented episode (A-EQA-like)."""

    question_id: str
    scene_id: str
    question: str
    answer: str
    category: str
    start_position: np.ndarray  # [3]
    start_yaw: float
    extra_answers: tuple[str, ...] = ()
    # Structured form (for the simulated VLM and the answer key) and evidence objects; empty
    # for questions loaded from real A-EQA files, which carry neither.
    structured: dict = field(default_factory=dict)
    evidence_ids: tuple[str, ...] = ()
    reference_path_m: float | None = None
