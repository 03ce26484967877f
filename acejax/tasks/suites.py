"""Named suites with fixed seeds: the episodes a run evaluates.

``demo*`` suites are small enough for CI and the README (minutes on 2 CPU cores: they also cap
each (sub)task at 20 decision steps instead of the protocol's 50); the others are at the scale
of the paper's splits: A-EQA's 184- and 41-question subsets, a GOAT-Bench
278-subtask subset and an HM3D-OVON-like set. Each suite draws its own houses (seed ranges do
not overlap), so no two suites share a scene.
"""

from __future__ import annotations

from dataclasses import dataclass

from acejax.config import SimConfig
from acejax.run.bank import SceneBank
from acejax.tasks.eqa import generate_suite
from acejax.tasks.episodes import EQAQuestion, NavEpisode
from acejax.tasks.loaders import parse_goat_scene, parse_ovon
from acejax.tasks.navigation import goat_scene, ovon_episodes, scene_key
from acejax.world.house import generate_house


class SuiteError(ValueError):
    """Unknown suite name or a suite that cannot be built."""


@dataclass(frozen=True)
class SuiteSpec:
    """eqa: questions over eqa_houses; ovon: episodes over ovon_houses; goat: subtasks over
    goat_houses (episodes of 5-10 subtasks, trimmed to exactly this many)."""

    description: str
    eqa: int = 0
    eqa_houses: tuple[int, ...] = ()
    ovon: int = 0
    ovon_houses: tuple[int, ...] = ()
    goat: int = 0
    goat_houses: tuple[int, ...] = ()
    seed: int = 0
    budget_eqa: int = 50  # decision steps per question (3D-Mem's A-EQA protocol)
    budget_goal: int = 50  # decision steps per navigation (sub)task


def _range(start: int, n: int) -> tuple[int, ...]:
    return tuple(range(start, start + n))


_DEMO_BUDGET = dict(budget_eqa=20, budget_goal=20)

SUITES: dict[str, SuiteSpec] = {
    "demo": SuiteSpec("one EQA question per A-EQA category, 2 OVON episodes, a 5-subtask GOAT "
                      "episode, over 3 houses", eqa=7, eqa_houses=(0, 1), ovon=2,
                      ovon_houses=(2,), goat=5, goat_houses=(2,), **_DEMO_BUDGET),
    "demo-eqa": SuiteSpec("7 EQA questions (one per category) over 2 houses", eqa=7,
                          eqa_houses=(0, 1), **_DEMO_BUDGET),
    "demo-ovon": SuiteSpec("4 OVON episodes over 2 houses", ovon=4, ovon_houses=(2, 3),
                           **_DEMO_BUDGET),
    "demo-goat": SuiteSpec("one GOAT episode of 5 subtasks", goat=5, goat_houses=(2,),
                           **_DEMO_BUDGET),
    "aeqa-184": SuiteSpec("184 EQA questions in A-EQA-184's category mix over 57 houses",
                          eqa=184, eqa_houses=_range(1000, 57)),
    "aeqa-41": SuiteSpec("41 EQA questions (the ablation subset's size) over 41 houses",
                         eqa=41, eqa_houses=_range(2000, 41)),
    "goat-278": SuiteSpec("GOAT-Bench-like 278-subtask subset over 36 houses", goat=278,
                          goat_houses=_range(3000, 36)),
    "ovon": SuiteSpec("200 OVON-like episodes over 40 houses", ovon=200,
                      ovon_houses=_range(4000, 40)),
}


@dataclass
class Suite:
    name: str
    spec: SuiteSpec
    bank: SceneBank
    questions: list[EQAQuestion]
    ovon: list[NavEpisode]
    goat: list[NavEpisode]

    def __len__(self) -> int:
        return len(self.questions) + len(self.ovon) + len(self.goat)


def _split(total: int, parts: int) -> list[int]:
    return [total // parts + (1 if k < total % parts else 0) for k in range(parts)]


def build_suite(name: str, sim: SimConfig = SimConfig()) -> Suite:
    """The scenes and episodes of suite ``name`` (deterministic)."""
    if name not in SUITES:
        raise SuiteError(f"unknown suite {name!r}; known: {', '.join(SUITES)}")
    spec = SUITES[name]
    seeds = list(dict.fromkeys(spec.eqa_houses + spec.ovon_houses + spec.goat_houses))
    bank = SceneBank([scene_key(generate_house(s)) for s in seeds], sim)
    key = lambda s: f"house-{s}"
    questions = []
    if spec.eqa:
        houses = {key(s): bank[key(s)].house for s in spec.eqa_houses}
        navs = {key(s): bank[key(s)].nav for s in spec.eqa_houses}
        questions = generate_suite(houses, spec.eqa, seed=spec.seed, navs=navs)
    ovon = []
    for s, n in zip(spec.ovon_houses, _split(spec.ovon, max(len(spec.ovon_houses), 1))):
        if n:
            sc = bank[key(s)]
            ovon += parse_ovon(ovon_episodes(sc.house, sc.nav, _vps(sc), n, spec.seed),
                               f"<suite {name}>")
    goat = []
    left = spec.goat
    for s in spec.goat_houses:
        if left <= 0:
            break
        sc = bank[key(s)]
        data = goat_scene(sc.house, sc.nav, _vps(sc), n_episodes=1, seed=spec.seed)
        tasks = data["episodes"][0]["tasks"][:left]
        data["episodes"][0]["tasks"] = tasks
        left -= len(tasks)
        goat += parse_goat_scene(data, f"<suite {name}>")
    if left > 0:
        raise SuiteError(f"suite {name}: houses supply {spec.goat - left} of {spec.goat} subtasks")
    return Suite(name, spec, bank, questions, ovon, goat)


def _vps(scene):
    from acejax.world.viewpoints import view_points
    return view_points(scene.house, scene.nav)
