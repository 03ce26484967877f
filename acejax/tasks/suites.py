"""Named suites with fixed seeds: the episodes a run evaluates, and suites read from episode
files over real scans (:func:`suite_from_files`).

``demo*`` suites are small enough for CI and the README (minutes on 2 CPU cores: they also cap
each (sub)task at 20 decision steps instead of the protocol's 50); the others are at the scale
of the paper's splits: A-EQA's 184- and 41-question subsets, a GOAT-Bench
278-subtask subset and an HM3D-OVON-like set. Each suite draws its own houses (seed ranges do
not overlap), so no two suites share a scene. ``procedural:eqa=N,ovon=N,goat=N,houses=H,seed=S``
draws a fresh split on seeds from 1,000,000 up, which no named suite uses
(:func:`procedural_spec`). OVON starts and GOAT subtasks lie 1-30 m of geodesic from their
goals (:data:`acejax.tasks.navigation.START_GEODESIC_M`); EQA questions whose evidence is seen
from the start beyond :data:`EQA_MAX_SEEN_AT_START` of the suite get a new start.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from acejax.config import SimConfig
from acejax.run.bank import SceneBank, is_procedural, mesh_level
from acejax.tasks.eqa import generate_suite
from acejax.tasks.episodes import EQAQuestion, Goal, NavEpisode
from acejax.tasks.habitat import position_to_habitat
from acejax.tasks.loaders import (EpisodeFileError, load_aeqa, parse_goat_scene, parse_ovon,
                                  read_json)
from acejax.tasks.navigation import goat_scene, instance_id_of, ovon_episodes
from acejax.world.category_names import canonical_category, describe_unknown, unknown_names
from acejax.world.mesh_navgrid import SNAP_M
from acejax.world.mesh_levels import floor_levels, start_levels
from acejax.world.mesh_scene import MeshLevel, MeshSceneError, MeshSceneSource, to_level_frame
from acejax.world.scene_files import SceneFiles, find_scene_files, scene_files


log = logging.getLogger(__name__)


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


# Share of EQA questions whose evidence may be seen from the start (issue 13: at most 30 %).
EQA_MAX_SEEN_AT_START = 0.25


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
    dropped: list[str] = field(default_factory=list)  # "FILE: EPISODE: why" a file suite left out
    notes: list[str] = field(default_factory=list)  # unknown names per file, instances left out

    def __len__(self) -> int:
        return len(self.questions) + len(self.ovon) + len(self.goat)


def _split(total: int, parts: int) -> list[int]:
    return [total // parts + (1 if k < total % parts else 0) for k in range(parts)]


PROCEDURAL = "procedural"
PROCEDURAL_SEED_BASE = 1_000_000  # house seeds of procedural:... suites start here
PROCEDURAL_SEEDS_PER_SPLIT = 10_000  # (no named suite draws a seed this high)
_PROCEDURAL_KEYS = ("eqa", "ovon", "goat", "houses", "seed")


def procedural_spec(name: str) -> SuiteSpec:
    """The spec of ``procedural:eqa=N,ovon=N,goat=N,houses=H,seed=S`` (any subset of the keys;
    eqa/ovon/goat default to 0, houses to 10, seed to 0): N EQA questions, N OVON episodes and
    N GOAT subtasks over the same H houses, seeds ``PROCEDURAL_SEED_BASE + S·10,000 + k``,
    k < H — a split no named suite shares."""
    body = name[len(PROCEDURAL) + 1:] if name.startswith(PROCEDURAL + ":") else None
    if body is None:
        raise SuiteError(f"suite {name!r}: not of the form procedural:eqa=N,ovon=N,goat=N,"
                         "houses=H,seed=S")
    vals = {"eqa": 0, "ovon": 0, "goat": 0, "houses": 10, "seed": 0}
    for part in filter(None, body.split(",")):
        key, eq, val = part.partition("=")
        key = key.strip()
        if key not in _PROCEDURAL_KEYS or not eq:
            raise SuiteError(f"suite {name!r}: {part!r} is not one of "
                             f"{', '.join(k + '=N' for k in _PROCEDURAL_KEYS)}")
        try:
            vals[key] = int(val)
        except ValueError:
            raise SuiteError(f"suite {name!r}: {key}={val!r} is not an integer") from None
        if vals[key] < 0:
            raise SuiteError(f"suite {name!r}: {key}={vals[key]} must be >= 0")
    H = vals["houses"]
    if not 1 <= H <= PROCEDURAL_SEEDS_PER_SPLIT:
        raise SuiteError(f"suite {name!r}: houses={H} must be in 1..{PROCEDURAL_SEEDS_PER_SPLIT}")
    if vals["eqa"] + vals["ovon"] + vals["goat"] == 0:
        raise SuiteError(f"suite {name!r}: asks for no episode (give eqa=, ovon= or goat=)")
    houses = _range(PROCEDURAL_SEED_BASE + vals["seed"] * PROCEDURAL_SEEDS_PER_SPLIT, H)
    return SuiteSpec(f"{vals['eqa']} EQA questions, {vals['ovon']} OVON episodes and "
                     f"{vals['goat']} GOAT subtasks over {H} fresh houses (split seed "
                     f"{vals['seed']})", eqa=vals["eqa"], eqa_houses=houses if vals["eqa"] else (),
                     ovon=vals["ovon"], ovon_houses=houses if vals["ovon"] else (),
                     goat=vals["goat"], goat_houses=houses if vals["goat"] else (),
                     seed=vals["seed"])


def is_suite_name(name: str) -> bool:
    """A named suite or a well-formed procedural:... spec."""
    if name in SUITES:
        return True
    try:
        procedural_spec(name)
    except SuiteError:
        return False
    return True


def suite_spec(name: str) -> SuiteSpec:
    """The spec of a named suite or of a procedural:... spec (SuiteError otherwise)."""
    if name in SUITES:
        return SUITES[name]
    if name.startswith(PROCEDURAL + ":"):
        return procedural_spec(name)
    raise SuiteError(f"unknown suite {name!r}; known: {', '.join(SUITES)}, or "
                     "procedural:eqa=N,ovon=N,goat=N,houses=H,seed=S")


def build_suite(name: str, sim: SimConfig = SimConfig()) -> Suite:
    """The scenes and episodes of suite ``name`` (a named suite or procedural:...;
    deterministic)."""
    spec = suite_spec(name)
    seeds = list(dict.fromkeys(spec.eqa_houses + spec.ovon_houses + spec.goat_houses))
    key = lambda s: f"house-{s}"  # = navigation.scene_key of the house (the bank builds it)
    bank = SceneBank([key(s) for s in seeds], sim)
    questions = []
    if spec.eqa:
        houses = {key(s): bank[key(s)].house for s in spec.eqa_houses}
        navs = {key(s): bank[key(s)].nav for s in spec.eqa_houses}
        questions = generate_suite(houses, spec.eqa, seed=spec.seed, navs=navs)
        questions = _limit_seen_at_start(questions, bank, spec.seed)
    ovon = []
    for s, n in zip(spec.ovon_houses, _split(spec.ovon, max(len(spec.ovon_houses), 1))):
        if n:
            sc = bank[key(s)]
            ovon += parse_ovon(ovon_episodes(sc.house, sc.nav, _vps(sc), n, spec.seed),
                               f"<suite {name}>")
    goat = []
    left = spec.goat
    # one episode (5-10 subtasks) per house, then a second and third round over the houses
    # while subtasks are missing; episode k of a house is the same whatever the rounds asked
    files = {}
    for rnd in range(3):
        for s in spec.goat_houses:
            if left <= 0:
                break
            sc = bank[key(s)]
            if s not in files or len(files[s]["episodes"]) <= rnd:
                files[s] = goat_scene(sc.house, sc.nav, _vps(sc), n_episodes=rnd + 1,
                                      seed=spec.seed)
            data = dict(files[s], episodes=[dict(files[s]["episodes"][rnd])])
            data["episodes"][0]["tasks"] = data["episodes"][0]["tasks"][:left]
            left -= len(data["episodes"][0]["tasks"])
            goat += parse_goat_scene(data, f"<suite {name}>")
    if left > 0:
        raise SuiteError(f"suite {name}: houses supply {spec.goat - left} of {spec.goat} subtasks")
    return Suite(name, spec, bank, questions, ovon, goat)


def _limit_seen_at_start(questions: list[EQAQuestion], bank: SceneBank, seed: int,
                         max_share: float = EQA_MAX_SEEN_AT_START) -> list[EQAQuestion]:
    """Questions whose evidence is seen from the start (``acejax.world.stats.seen_from``),
    beyond ``max_share`` of all, get a new start: a reachable cell ≥ 0.3 m from obstacles from
    which no evidence object is seen, drawn by a stream seeded by (seed, question index); their
    reference path is measured again from there. The others are left as they are."""
    from acejax.world.stats import seen_from

    allowed = int(math.floor(max_share * len(questions)))
    out = []
    for n, q in enumerate(questions):
        sc = bank[q.scene_id]
        ids = [int(i) for i in q.evidence_ids]
        if not ids or not seen_from(sc.house, q.start_position[:2], ids).any():
            out.append(q)
            continue
        if allowed > 0:
            allowed -= 1
            out.append(q)
            continue
        out.append(_redraw_start(q, sc, ids, np.random.default_rng([int(seed), n, 0xE0A])))
    return out


def _redraw_start(q: EQAQuestion, sc, ids: list[int], rng: np.random.Generator) -> EQAQuestion:
    from scipy import ndimage

    from acejax.world.geodesic import host_distance_m
    from acejax.world.stats import seen_from
    from acejax.world.viewpoints import object_view_points

    nav = sc.nav
    clear = ndimage.distance_transform_edt(nav.reachable) * nav.spec.cell_m >= 0.3
    cells = np.argwhere(clear if clear.any() else nav.reachable)
    views = [object_view_points(sc.house, i, nav) for i in ids]
    views = np.concatenate([v for v in views if len(v)] or [np.zeros((0, 2), np.int64)])
    for ij in cells[rng.permutation(len(cells))[:200]]:
        xy = nav.spec.to_world(ij)
        if seen_from(sc.house, xy, ids).any():
            continue
        field = host_distance_m(nav.reachable, ij[None], nav.spec.cell_m)
        path = float(field[views[:, 0], views[:, 1]].min()) if len(views) else None
        start = np.array([float(xy[0]), float(xy[1]), float(q.start_position[2])], np.float32)
        return dataclasses.replace(q, start_position=start, reference_path_m=path)
    log.warning("question %s: no start among 200 draws hides its evidence; it keeps its start",
                q.question_id)
    return q


def _vps(scene):
    from acejax.world.viewpoints import view_points
    return view_points(scene.house, scene.nav)


# ---------------------------------------------------------------------------------------------
# suites from episode files over real scans

FILES_SUITE = "files"


def _episode_files(paths) -> list[Path]:
    out = []
    for p in paths:
        p = Path(p)
        if p.is_dir():
            found = sorted(q for q in p.iterdir() if q.name.endswith((".json", ".json.gz")))
            if not found:
                raise EpisodeFileError(p, "<folder>", "holds no .json or .json.gz episode file")
            out += found
        elif p.is_file():
            out.append(p)
        else:
            raise EpisodeFileError(p, "<file>", "no such file or folder")
    return out


def _read_files(paths) -> list[tuple[str, EQAQuestion | NavEpisode, str]]:
    """(task, episode or question, the file it came from) of episode files and folders of
    them, in file order (the schema is told from the content: a list of questions,
    ``goals_by_category`` or ``goals`` with task lists)."""
    out = []
    for path in _episode_files(paths):
        data = read_json(path)
        if isinstance(data, list):
            out += [("eqa", q, str(path)) for q in load_aeqa(path)]
        elif isinstance(data, dict) and "goals_by_category" in data:
            out += [("ovon", e, str(path)) for e in parse_ovon(data, path)]
        elif isinstance(data, dict) and "goals" in data:
            out += [("goat", e, str(path)) for e in parse_goat_scene(data, path)]
        else:
            raise EpisodeFileError(path, "<root>", "neither an A-EQA question list, an "
                                   "HM3D-OVON file (goals_by_category) nor a GOAT-Bench scene "
                                   "file (goals)")
    return out


def read_episode_files(paths) -> tuple[list[EQAQuestion], list[NavEpisode], list[NavEpisode]]:
    """(A-EQA questions, OVON episodes, GOAT episodes) of episode files and folders of them."""
    tagged = _read_files(paths)
    return tuple([e for t, e, _ in tagged if t == kind] for kind in ("eqa", "ovon", "goat"))


class NoEpisodeError(SuiteError):
    """Every episode of the files was left out; ``dropped`` holds one line per episode
    ("FILE: EPISODE: why") and ``notes`` the per-file diagnostics, for the caller to print."""

    def __init__(self, message: str, dropped, notes=()):
        super().__init__(message)
        self.dropped, self.notes = list(dropped), list(notes)


def _file_position(xyz) -> list[float]:
    """A position as the episode file gives it (Habitat's y-up frame), metres, 3 decimals."""
    return [round(float(v), 3) for v in position_to_habitat(np.asarray(xyz, np.float64))]


def _annotation_file(sf: SceneFiles) -> str:
    return str(sf.semantic_txt or sf.mesh)


def _check_goals(ep: NavEpisode, sf: SceneFiles, drawn: set[int], named: Mapping[int, str],
                 given: dict[int, str]) -> tuple[NavEpisode | None, str | None, list[str]]:
    """``ep`` as the scan of ``sf`` can simulate it: (episode, None, notes), or (None, why,
    []) when it cannot. An "object" goal (any instance of its category) keeps the instances the
    scan holds, and each one it cannot is a note; a goal left with none, or a description or
    image goal on an instance the scan cannot hold, leaves the episode out. The names the
    episode gives instances the scan leaves unnamed are added to ``given``.

    drawn: ids that label faces of its mesh; named: id -> the scan's category (vocabulary
    names); given: id -> the category earlier episodes gave an instance the scan leaves
    unnamed."""
    if not drawn:
        return None, (f"scene {ep.scene_id} has no instance labels ({sf.mesh} labels no face), "
                      "so no goal can be found in it; HM3D keeps them in <scene>.semantic.glb "
                      "with <scene>.semantic.txt"), []
    mine: dict[int, str] = {}
    goals, notes = [], []
    for k, g in enumerate(ep.goals):
        keep, bad = [], []
        for j, name in enumerate(g.instance_ids):
            why = _instance_problem(name, g.category, drawn, named, {**given, **mine}, sf)
            if why is None:
                keep.append(j)
                iid = instance_id_of(name)
                if iid not in named:
                    mine[iid] = g.category
            else:
                bad.append(why)
        if not bad:
            goals.append(g)
            continue
        if g.goal_type != "object" or not keep:
            return None, f"goal {k}: {bad[0]}", []
        notes += [f"goal {k}: an instance left out ({len(keep)} of {len(g.instance_ids)} "
                  f"kept): {w}" for w in bad]
        per_instance = len(g.positions) == len(g.instance_ids)
        goals.append(dataclasses.replace(
            g, instance_ids=tuple(g.instance_ids[j] for j in keep),
            positions=np.asarray(g.positions)[keep] if per_instance else g.positions))
    given.update(mine)
    return dataclasses.replace(ep, goals=tuple(goals)), None, notes


def _instance_problem(name: str, category: str, drawn: set[int], named: Mapping[int, str],
                      given: Mapping[int, str], sf: SceneFiles) -> str | None:
    """Why goal object ``name`` of ``category`` is not an instance of the scan, or None."""
    try:
        iid = instance_id_of(name)
    except ValueError as e:
        return str(e)
    if iid not in drawn:
        return f"object {name!r}: the scene has no instance {iid}"
    scan = named.get(iid)
    if scan is not None and scan != category:
        return (f"object {name!r}: instance {iid} is a {scan!r} in {_annotation_file(sf)}, "
                f"not a {category!r}")
    other = given.get(iid) if scan is None else None
    if other is not None and other != category:
        return (f"object {name!r}: instance {iid} is a {other!r} in another goal of the files, "
                f"not a {category!r}")
    return None


def _unknown_note(path: str, what: str, counts: Counter) -> list[str]:
    if not counts:
        return []
    return [f"{path}: names outside the vocabulary (kept as named), {what} per name: "
            f"{describe_unknown(counts)}"]


def _shift_goal(g: Goal, dz: float) -> Goal:
    pose = None
    if g.image_pose is not None:
        (x, y, z), yaw = g.image_pose
        pose = ((x, y, z - dz), yaw)
    return dataclasses.replace(g, positions=to_level_frame(g.positions, dz),
                               view_points=to_level_frame(g.view_points, dz), image_pose=pose)


def _into_level(e, key: str, dz: float):
    """An episode or question moved onto scene ``key`` and into its level frame."""
    start = to_level_frame(e.start_position, dz)
    if isinstance(e, EQAQuestion):
        return dataclasses.replace(e, scene_id=key, start_position=start)
    return dataclasses.replace(e, scene_id=key, start_position=start,
                               goals=tuple(_shift_goal(g, dz) for g in e.goals))


def suite_from_files(episode_paths, scene_dir=None, scenes=None,
                     sim: SimConfig = SimConfig(), budget: int = 50) -> Suite:
    """The suite of real episode files (A-EQA question JSON, GOAT-Bench scene JSON,
    HM3D-OVON JSON(.gz); files or folders of them) over their scans.

    Each scene named by an episode resolves through ``scenes`` (scene key -> mesh path or
    SceneFiles), then ``scene_dir`` (HM3D's layout, ``acejax.world.scene_files``); keys
    ``house-<seed>`` with no file are procedural houses. Every file is checked to exist before
    any is loaded: a scene without a file, or a file that cannot be read, refuses the run. A
    scan whose episodes start on several floors becomes one scene per level, keyed
    ``<scene>:L<k>`` (k counts the scan's floor levels from the lowest,
    ``acejax.world.mesh_levels``); episodes move into their level's frame
    (``acejax.world.mesh_scene``).

    An episode that cannot be simulated is left out, not the run: ``Suite.dropped`` holds one
    line per such episode, "FILE: EPISODE: why", positions in the file's own frame (Habitat
    y-up). Reasons: a navigation goal on a scan with no instance labels; a goal object id not
    of the form <category>_<id>, or naming an instance no face of the scan carries
    ("toilet_999"), or one the scan calls something else ("toilet_5" where instance 5 is a
    bed; names compared in the vocabulary's names, :mod:`acejax.world.category_names`; an
    instance the scan leaves unnamed takes the goal's name, and two goals may not name it
    differently); a start on no floor level of the scan (no floor under it, or on
    furniture); a level that cannot be built (no navigable cell near any of its starts); a
    start farther than 0.5 m from any navigable cell; a goal no navigable cell of the start's
    level sees (on another floor: levels have no stairs). An "object" goal (any instance of
    its category, as OVON's) keeps the instances the scan holds and lists each one it cannot
    in ``Suite.notes``; a goal with none left, or a description or image goal on such an
    instance, leaves its episode out (a GOAT episode whole: its subtasks run as one
    sequence). When nothing is left, :class:`NoEpisodeError` carries the lines.
    ``Suite.notes`` also holds one line per episode or annotation file that uses names
    outside the vocabulary, with their counts.
    """
    tagged = _read_files(episode_paths)
    tasks = [(t, e) for t, e, _ in tagged]
    if not tasks:
        raise SuiteError(f"episode files {list(map(str, episode_paths))}: no episodes")
    origin = {id(e): path for _, e, path in tagged}  # episode -> its file

    def left_out(t, e, why: str) -> str:
        return f"{origin[id(e)]}: {_episode_name(t, e)}: {why}"

    notes: list[str] = []
    for path in dict.fromkeys(p for _, _, p in tagged):
        counts = unknown_names(g.category for t, e, p in tagged if p == path and t != "eqa"
                               for g in e.goals)
        notes += _unknown_note(path, "goals", counts)
    scenes = dict(scenes or {})
    files: dict[str, SceneFiles] = {}
    for key in dict.fromkeys(e.scene_id for _, e in tasks):
        if key in scenes:
            files[key] = scene_files(scenes[key]).check()
        elif scene_dir is not None and not is_procedural(key):
            files[key] = find_scene_files(key, scene_dir).check()
        elif not is_procedural(key):
            raise SuiteError(f"scene {key!r} of the episode files: no mesh given (pass "
                             "--scene-dir DIR or a scenes mapping)")
        elif scene_dir is not None:
            try:  # an exported procedural house may lie in the folder; else it is generated
                files[key] = find_scene_files(key, scene_dir).check()
            except ValueError:
                pass
    dropped: list[str] = []
    sources: dict[str, MeshLevel] = {}
    placed: list[tuple[str, object, object]] = []  # (task, in its level's frame, as read)
    for key in dict.fromkeys(e.scene_id for _, e in tasks):
        mine = [(t, e) for t, e in tasks if e.scene_id == key]
        if key not in files:
            placed += [(t, e, e) for t, e in mine]
            continue
        mesh = files[key].load()
        named = {int(i): c for i, c in ((i, canonical_category((a or {}).get("category") or ""))
                                         for i, a in mesh.instances.items()) if c}
        notes += _unknown_note(_annotation_file(files[key]), "instances",
                               unknown_names(named.values()))
        drawn = set(np.unique(mesh.face_instance[mesh.face_instance >= 0]).tolist())
        cats: dict[int, str] = {}
        checked = []
        for t, e in mine:
            if t == "eqa":
                checked.append((t, e))
                continue
            ok, why, trimmed = _check_goals(e, files[key], drawn, named, cats)
            if ok is None:
                dropped.append(left_out(t, e, why))
                continue
            origin[id(ok)] = origin[id(e)]
            notes += [left_out(t, e, n) for n in trimmed]
            checked.append((t, ok))
        mine = checked
        if not mine:
            continue
        starts = np.stack([np.asarray(e.start_position, np.float64) for _, e in mine])
        levels = floor_levels(mesh.vertices, mesh.faces)
        level, why = start_levels(mesh.vertices, mesh.faces, levels, starts)
        used = sorted(set(level[level >= 0].tolist()))
        for k in used:  # keys L<k> count the scan's floor levels from the lowest
            lkey = key if len(used) == 1 else f"{key}:L{k}"
            z = levels[k].z
            members = [m for m, lv in zip(mine, level) if lv == k]
            try:  # built here so that a level that cannot be simulated drops its episodes only
                sources[lkey] = mesh_level(MeshSceneSource(mesh, starts[level == k], z, cats),
                                           sim, lkey)
            except MeshSceneError as err:
                dropped += [left_out(t, e, f"start at {_file_position(e.start_position)} in "
                                           f"the file's frame, its level cannot be simulated: "
                                           f"{err}") for t, e in members]
                continue
            placed += [(t, _into_level(e, lkey, z), e) for t, e in members]
        dropped += [left_out(t, e, f"{w} (start at {_file_position(e.start_position)} in "
                                   "the file's frame)")
                    for (t, e), lv, w in zip(mine, level, why) if lv < 0]
    name = ", ".join(str(p) for p in episode_paths)
    if not placed:
        raise _nothing_left(name, dropped, notes)
    bank = SceneBank(list(dict.fromkeys(p[1].scene_id for p in placed)), sim, meshes=sources)
    kept = []
    for t, e, read in placed:
        sc = bank[e.scene_id]
        near = np.linalg.norm(sc.snap(e.start_position[:2]) - np.asarray(e.start_position[:2]))
        if sc.level is not None and near > SNAP_M:
            dropped.append(left_out(t, read, f"start {_file_position(read.start_position)} "
                                             f"(the file's frame) is {near:.2f} m from the "
                                             "navigable area"))
            continue
        unseen = _unseen_goal(e, sc) if t != "eqa" and sc.level is not None else None
        if unseen is not None:
            dropped.append(left_out(t, read, unseen))
            continue
        kept.append((t, e))
    if not kept:
        bank.close()
        raise _nothing_left(name, dropped, notes)
    spec = SuiteSpec(f"episodes of {name}", budget_eqa=budget, budget_goal=budget)
    by = {kind: [e for t, e in kept if t == kind] for kind in ("eqa", "ovon", "goat")}
    return Suite(FILES_SUITE, spec, bank, by["eqa"], by["ovon"], by["goat"], dropped, notes)


def _unseen_goal(e: NavEpisode, sc) -> str | None:
    """Why a goal of ``e`` cannot be reached on its scan level ``sc``: no navigable cell of the
    level sees any of its instances (it stands on another floor: levels have no stairs), or
    None."""
    for k, g in enumerate(e.goals):
        ids = [instance_id_of(n) for n in g.instance_ids]
        if not len(sc.view_point_cells(ids)):
            return (f"goal {k}: no navigable cell of level {e.scene_id} sees "
                    f"{', '.join(map(repr, g.instance_ids))} (on another floor, or out of "
                    "sight of the floor); scan levels have no stairs")
    return None


def _nothing_left(name: str, dropped: list[str], notes: list[str]) -> NoEpisodeError:
    first = f"; the first: {dropped[0]}" if dropped else ""
    return NoEpisodeError(f"no episode of {name} can be simulated: all {len(dropped)} left "
                          f"out{first}", dropped, notes)


def _episode_name(task: str, e) -> str:
    return f"{task} {e.question_id}" if task == "eqa" else f"{task} {e.scene_id}/{e.episode_id}"
