"""Jobs: one episode under one configuration, the unit of continuous batching.

A sweep of C configurations over E episodes is C×E jobs of one run; the job id names both,
so results are keyed by (configuration, episode) and a resumed run knows what is done.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from acejax.tasks.episodes import EQAQuestion, Goal, NavEpisode

TASKS = ("eqa", "ovon", "goat")


@dataclass(frozen=True)
class Job:
    job_id: str  # "<config name>/<episode id>"
    config_index: int
    config_name: str
    task: str  # one of TASKS
    episode_id: str
    scene: str
    start_xy: np.ndarray  # [2] world m
    start_yaw: float
    question: EQAQuestion | None = None
    goals: tuple[Goal, ...] = ()

    @property
    def answer_oriented(self) -> bool:
        return self.task == "eqa"


def eqa_job(q: EQAQuestion, config_index: int, config_name: str) -> Job:
    return Job(f"{config_name}/{q.question_id}", config_index, config_name, "eqa",
               q.question_id, q.scene_id, np.asarray(q.start_position[:2], np.float32),
               float(q.start_yaw), question=q)


def nav_job(ep: NavEpisode, task: str, config_index: int, config_name: str) -> Job:
    eid = f"{ep.scene_id}-{task}-{ep.episode_id}"
    return Job(f"{config_name}/{eid}", config_index, config_name, task, eid, ep.scene_id,
               np.asarray(ep.start_position[:2], np.float32), float(ep.start_yaw), goals=ep.goals)
