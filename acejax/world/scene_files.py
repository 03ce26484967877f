"""Where a scan's files are: a scene key (as episode files name scenes) -> its mesh and
semantic annotation files, in HM3D's layout or given explicitly.

HM3D lays a scene out as ``<split>/<NNNNN>-<hash>/<hash>.basis.glb`` (textured mesh),
``<hash>.semantic.glb`` (the same geometry coloured by instance) and ``<hash>.semantic.txt``
(colour -> instance id and category). Episode files name a scene by ``<hash>.basis.glb``
(GOAT-Bench, HM3D-OVON) or by its folder ``<NNNNN>-<hash>`` (A-EQA). :func:`find_scene_files`
looks, in ``scene_dir`` and up to two folder levels below it, for (in this order)
``<stem>.semantic.glb`` with ``<stem>.semantic.txt`` (labelled), ``<stem>.basis.glb``,
``<stem>.glb``, ``<stem>.ply``, ``<stem>.obj`` — a GLB exported by acejax carries its labels
itself. Missing files raise :class:`~acejax.world.mesh.SceneFileError` naming what was looked for.

Textured views: a labelled ``.semantic.glb`` is paired with the scan's textured mesh beside it,
``<stem>.glb`` (HM3D's "glb" archive: plain JPEG/PNG textures) or else ``<stem>.basis.glb``
(whose Basis Universal textures trimesh cannot decode: such a scan renders untextured, with a
warning). Loading the pair renders the textured mesh with the semantic mesh's labels moved
onto its faces (:mod:`acejax.world.label_transfer`, which says why one mesh is cast, not two).
"""

from __future__ import annotations

import logging
import os
import re
from dataclasses import dataclass
from pathlib import Path

from acejax.world.mesh import SceneFileError, SceneMesh, load_scene_mesh

_log = logging.getLogger(__name__)

# HM3D's plain .glb first: its JPEG textures decode, a .basis.glb's KTX2 ones cannot here.
MESH_SUFFIXES = (".glb", ".basis.glb", ".ply", ".obj")
RENDER_SUFFIXES = (".glb", ".basis.glb")  # textured partners of a .semantic.glb, preferred first
_HM3D_FOLDER = re.compile(r"^(?:\d+-)+(?:hm3d-)?(?P<hash>[A-Za-z0-9]+)$")


@dataclass(frozen=True)
class SceneFiles:
    """mesh: the mesh file; semantic_txt: its HM3D annotation table (None: the mesh carries
    its labels itself, or has none); render: the textured mesh that colour renders come from
    when ``mesh`` is a semantic mesh (None: ``mesh`` itself)."""

    mesh: Path
    semantic_txt: Path | None = None
    render: Path | None = None

    def check(self) -> "SceneFiles":
        """Raise SceneFileError naming the first file that does not exist."""
        for p in (self.mesh, self.semantic_txt, self.render):
            if p is not None and not Path(p).is_file():
                raise SceneFileError(f"{p}: no such file")
        return self

    def load(self) -> SceneMesh:
        """The scene's mesh: ``mesh`` with its labels, or, with a ``render`` mesh, that mesh
        (geometry and textures) carrying ``mesh``'s labels."""
        labelled = load_scene_mesh(self.mesh, semantic_txt=self.semantic_txt)
        if self.render is None:
            if str(self.mesh).endswith(".semantic.glb"):
                _log.warning("%s: no textured <stem>.glb or .basis.glb beside it, so its colour "
                             "renders show instance colours (false colour), also to a real VLM",
                             self.mesh)
            return labelled
        from acejax.world.label_transfer import transfer_labels

        return transfer_labels(load_scene_mesh(self.render), labelled)


def scene_stems(key: str) -> list[str]:
    """File name stems a scene key may go by: "x/TEEsavR23oF.basis.glb" -> ["TEEsavR23oF"],
    "00824-Dd4bFSTQ8gi" -> ["00824-Dd4bFSTQ8gi", "Dd4bFSTQ8gi"]."""
    name = os.path.basename(str(key).rstrip("/"))
    for suffix in sorted((".semantic.glb",) + MESH_SUFFIXES, key=len, reverse=True):
        if name.endswith(suffix):  # the longest first: "x.basis.glb" is not "x.basis" + ".glb"
            name = name[: -len(suffix)]
            break
    stems = [name]
    m = _HM3D_FOLDER.match(name)
    if m and m.group("hash") != name:
        stems.append(m.group("hash"))
    return stems


def find_scene_files(key: str, scene_dir: str | os.PathLike) -> SceneFiles:
    """The files of scene ``key`` under ``scene_dir`` (see the module docstring)."""
    root = Path(scene_dir)
    if not root.is_dir():
        raise SceneFileError(f"{root}: scene folder does not exist")
    folders = [root] + sorted(p for p in root.iterdir() if p.is_dir())
    folders += sorted(q for p in folders[1:] for q in p.iterdir() if q.is_dir())
    stems = scene_stems(key)
    for stem in stems:
        for folder in folders:
            sem_glb, sem_txt = folder / f"{stem}.semantic.glb", folder / f"{stem}.semantic.txt"
            if sem_glb.is_file() and sem_txt.is_file():
                return SceneFiles(sem_glb, sem_txt, _render_partner(sem_glb))
            for suffix in MESH_SUFFIXES:
                p = folder / f"{stem}{suffix}"
                if p.is_file():
                    return SceneFiles(p)
    kinds = (".semantic.glb+.semantic.txt",) + MESH_SUFFIXES
    names = ", ".join(f"{s}{x}" for s in stems for x in kinds)
    raise SceneFileError(f"{root}: no mesh for scene {key!r} (looked for {names} in it and "
                         "two folder levels below)")


def _render_partner(semantic_glb: Path) -> Path | None:
    """The textured mesh beside ``<stem>.semantic.glb`` (RENDER_SUFFIXES order), or None."""
    stem = semantic_glb.name[: -len(".semantic.glb")]
    for suffix in RENDER_SUFFIXES:
        p = semantic_glb.with_name(stem + suffix)
        if p.is_file():
            return p
    return None


def scene_files(value) -> SceneFiles:
    """A SceneFiles from a path (str / PathLike; a ``.semantic.glb`` picks up its
    ``.semantic.txt`` and its textured partner) or a SceneFiles."""
    if isinstance(value, SceneFiles):
        return value
    p = Path(value)
    if p.name.endswith(".semantic.glb"):
        txt = p.with_name(p.name[: -len(".semantic.glb")] + ".semantic.txt")
        return SceneFiles(p, txt if txt.is_file() else None, _render_partner(p))
    return SceneFiles(p)
