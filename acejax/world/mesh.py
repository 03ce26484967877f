"""Scene meshes: export procedural houses to GLB with per-face instance ids, and load GLB / PLY /
OBJ files (with or without instance labels) into one host-side :class:`SceneMesh`.

Conventions
- A :class:`SceneMesh` is z-up, metres, like the rest of acejax.
- GLB files are written in glTF's own convention (y-up): world (x, y, z) is stored as
  (x, z, -y), and the file's extras say so (``acejax.up = "y"``). Loading with ``up="auto"``
  converts any GLB back to z-up (glTF is y-up by specification; Habitat/HM3D scenes are y-up
  too), and leaves PLY/OBJ as they are (z-up); ``up="y"`` or ``up="z"`` forces either.
- Instance ids survive a round trip as one glTF node per instance named ``instance_<id>``; the
  file's extras also carry each instance's category, room, colour name, state and support.
  Loaders recognise instance labels in: GLB/OBJ node or object names ``instance_<id>``; PLY face
  properties (``instance``, ``instance_id``, ``object_id``, ``objectId``, ``label``); and HM3D
  semantic meshes, whose per-vertex colours map to ids through the ``*.semantic.txt`` file given
  as ``semantic_txt``. Faces without a label get -1.
- Textures: a textured GLB/GLTF (glTF base-colour textures, UV set 0) keeps its images and
  per-corner UVs in ``SceneMesh.texture`` (:mod:`acejax.world.texture`), which the renderer
  samples; each textured face's ``face_rgb`` is its texel at the face's UV centroid. That
  is also how HM3DSem's semantic meshes, whose instance colours live in a texture atlas (one
  constant-colour region per face), map to instance ids: the centroid texel is looked up in
  the ``*.semantic.txt``; faces whose texels near their corners disagree with it are counted
  and reported in a warning. A semantic mesh keeps no texture (its colours are labels, not
  appearance). Images that cannot be decoded (e.g. Basis Universal / KTX2 textures, which
  trimesh does not read) leave their faces untextured, with a warning naming the file.

Errors: a missing, unreadable or malformed file raises :class:`SceneFileError` naming the file;
exports write a temporary file next to the target and ``os.replace`` it, so a failed export
leaves nothing behind.
"""

from __future__ import annotations

import csv
import json
import logging
import os
import re
import tempfile
from dataclasses import dataclass, field

import numpy as np

from acejax.world.texture import CENTROID, MeshTexture, face_texels, sample_faces
from acejax.world.types import House

log = logging.getLogger(__name__)

NODE_RE = re.compile(r"^instance_(\d+)$")
PLY_LABEL_FIELDS = ("instance", "instance_id", "object_id", "objectId", "label")
UNCOLOURED_RGB = (160, 160, 160)  # base colour of faces that carry no colour and no texture
# world z-up -> glTF y-up, and back
Z_TO_Y = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], np.float64)
Y_TO_Z = Z_TO_Y.T


class SceneFileError(ValueError):
    """A scene file is missing, unreadable or malformed; the message names the file."""


@dataclass(frozen=True)
class SceneMesh:
    """A triangle mesh with per-face labels, z-up metres.

    vertices:      [V, 3] float32.
    faces:         [F, 3] int32 vertex indices.
    face_instance: [F] int32 instance id per face (-1: unlabelled).
    face_rgb:      [F, 3] uint8 colour per face, or None when the file has no colours.
    instances:     instance id -> attributes (category, room_id, ...) when the file carries them.
    source:        the file it came from ("" when built in memory).
    texture:       its textures (:class:`~acejax.world.texture.MeshTexture`), or None.
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_instance: np.ndarray
    face_rgb: np.ndarray | None = None
    instances: dict[int, dict] = field(default_factory=dict)
    source: str = ""
    texture: MeshTexture | None = None

    @property
    def num_faces(self) -> int:
        return int(self.faces.shape[0])


# corner k of a box = (x, y, z) bits of k; two counter-clockwise (outward) triangles per side
_CORNERS = np.array([[(k >> 0) & 1, (k >> 1) & 1, (k >> 2) & 1] for k in range(8)], bool)
_QUADS = np.array([[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]])
_BOX_TRIS = np.concatenate([_QUADS[:, [0, 1, 2]], _QUADS[:, [0, 2, 3]]])  # [12, 3]


def boxes_to_triangles(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Triangulate boxes lo..hi [K, 3]: vertices [8K, 3] float32 and faces [12K, 3] int32
    (box k owns vertices 8k..8k+7 and faces 12k..12k+11)."""
    lo = np.asarray(lo, np.float32)
    hi = np.asarray(hi, np.float32)
    verts = np.where(_CORNERS[None], hi[:, None, :], lo[:, None, :]).reshape(-1, 3)
    faces = (_BOX_TRIS[None] + 8 * np.arange(len(lo))[:, None, None]).reshape(-1, 3)
    return verts.astype(np.float32), faces.astype(np.int32)


def _instance_attrs(house: House) -> dict[int, dict]:
    return {i.id: dict(category=i.category, room_id=i.room_id, color_name=i.color_name,
                       rgb=list(i.rgb), state=i.state, support_id=i.support_id) for i in house.instances}


def house_mesh(house: House) -> SceneMesh:
    """The house's boxes as one labelled triangle mesh (faces in box order)."""
    v, f = boxes_to_triangles(house.boxes.lo, house.boxes.hi)
    return SceneMesh(v, f, np.repeat(house.boxes.instance.astype(np.int32), 12),
                     np.repeat(house.boxes.rgb.astype(np.uint8), 12, axis=0), _instance_attrs(house))


# ---------------------------------------------------------------------------------------------
# export


def _atomic_write(path: str, data: bytes) -> None:
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise SceneFileError(f"{path}: folder {folder} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=os.path.splitext(path)[1], dir=folder)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def export_glb(house: House, path: str | os.PathLike) -> None:
    """Write ``house`` as a GLB: one node per instance (``instance_<id>``), vertex colours per box,
    y-up per glTF, instance attributes in the scene extras."""
    import trimesh

    path = os.fspath(path)
    scene = trimesh.Scene()
    b = house.boxes
    for inst in house.instances:
        ids = np.asarray(inst.box_ids, np.int64)
        if not len(ids):
            continue
        v, f = boxes_to_triangles(b.lo[ids], b.hi[ids])
        v = (v.astype(np.float64) @ Z_TO_Y.T).astype(np.float32)
        m = trimesh.Trimesh(v, f, process=False)
        colors = np.concatenate([np.repeat(b.rgb[ids], 8, axis=0), np.full((8 * len(ids), 1), 255, np.uint8)], 1)
        m.visual = trimesh.visual.ColorVisuals(m, vertex_colors=colors)
        name = f"instance_{inst.id}"
        scene.add_geometry(m, node_name=name, geom_name=name)
    scene.metadata["acejax"] = {"format": 1, "up": "y", "seed": int(house.seed),
                                "instances": {str(k): v for k, v in _instance_attrs(house).items()}}
    try:
        data = scene.export(file_type="glb")
    except Exception as e:  # pragma: no cover - trimesh failure on valid input
        raise SceneFileError(f"{path}: GLB export failed: {e}") from e
    _atomic_write(path, data)


# ---------------------------------------------------------------------------------------------
# loading


def _face_colors_from_vertices(mesh) -> np.ndarray | None:
    """[F, 3] uint8 per-face colours of an untextured trimesh (face colours, the first corner's
    vertex colour, or a texture-less material's main colour), None when it has none."""
    vis = mesh.visual
    try:
        if vis.kind == "face":
            return np.asarray(vis.face_colors, np.uint8)[:, :3]
        if vis.kind == "texture":
            vis = vis.to_color()
        if vis.kind == "vertex":
            vc = np.asarray(vis.vertex_colors, np.uint8)[:, :3]
            return vc[np.asarray(mesh.faces)[:, 0]]
    except Exception:  # a material trimesh cannot turn into colours: no colours
        return None
    return None


def _base_color_image(vis) -> np.ndarray | None:
    """The [h, w, 3] uint8 base-colour image of a textured trimesh visual (times the material's
    base colour factor), None when it has no decodable image."""
    mat = getattr(vis, "material", None)
    img = getattr(mat, "baseColorTexture", None)
    if img is None:
        img = getattr(mat, "image", None)  # SimpleMaterial (OBJ/MTL-style)
    if img is None:
        return None
    try:
        rgb = np.asarray(img.convert("RGB"), np.uint8)
    except Exception:  # PIL decodes lazily: a corrupt image fails only here
        return None
    factor = getattr(mat, "baseColorFactor", None)
    if factor is not None and np.any(np.asarray(factor)[:3] < 255):
        f = np.asarray(factor, np.float64)[:3] / 255.0
        rgb = np.clip(np.round(rgb * f), 0, 255).astype(np.uint8)
    return np.ascontiguousarray(rgb)


def _texture_of(path: str, geom, images: list,
                image_index: dict) -> tuple[np.ndarray, np.ndarray] | None:
    """(face_image [f] int32, face_uv [f, 3, 2] float32 glTF UVs) of a textured trimesh of file
    ``path``, adding its image to ``images`` (one entry per material); None without texture."""
    vis = geom.visual
    if getattr(vis, "kind", None) != "texture" or getattr(vis, "uv", None) is None:
        return None
    if len(vis.uv) != len(geom.vertices):
        raise SceneFileError(f"{path}: {len(vis.uv)} texture coordinates for "
                             f"{len(geom.vertices)} vertices")
    mat = getattr(vis, "material", None)
    key = id(mat)
    if key not in image_index:
        img = _base_color_image(vis)
        image_index[key] = -1 if img is None else len(images)
        if img is not None:
            images.append(img)
    k = image_index[key]
    if k < 0:
        return None
    uv = np.asarray(vis.uv, np.float32)[np.asarray(geom.faces)]  # [f, 3, 2], trimesh: v up
    uv[..., 1] = 1.0 - uv[..., 1]  # trimesh flips glTF's v on load; back to glTF's
    return np.full(len(geom.faces), k, np.int32), uv


def read_semantic_txt(path: str | os.PathLike) -> dict[tuple[int, int, int], tuple[int, str]]:
    """HM3D ``*.semantic.txt``: lines ``id,HEXCOLOR,"category",region`` → {rgb: (id, category)}.

    Categories are returned as annotated (a quoted name may hold commas); they are mapped
    onto the vocabulary where they are used (:mod:`acejax.world.category_names`)."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise SceneFileError(f"{path}: no such semantic annotation file")
    table = {}
    with open(path, encoding="utf-8") as fh:
        for n, line in enumerate(fh, 1):
            line = line.strip()
            if not line or not line[0].isdigit():
                continue  # header
            parts = [p.strip() for p in next(csv.reader([line], skipinitialspace=True))]
            try:
                iid = int(parts[0])
                hexc = parts[1].lstrip("#")
                rgb = (int(hexc[0:2], 16), int(hexc[2:4], 16), int(hexc[4:6], 16))
            except (ValueError, IndexError) as e:
                raise SceneFileError(f"{path}:{n}: expected 'id,HEXCOLOR,\"category\",region', got {line!r}") from e
            cat = parts[2] if len(parts) > 2 else ""
            table[rgb] = (iid, cat)
    if not table:
        raise SceneFileError(f"{path}: no annotation lines")
    return table


def _parse_obj(path: str):
    """Minimal OBJ reader (v, f, o/g): positions, optional vertex colours, fan-triangulated
    faces and the object name in force at each face."""
    verts, colors, faces, names = [], [], [], []
    current = ""
    with open(path, encoding="utf-8", errors="strict") as fh:
        for n, raw in enumerate(fh, 1):
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            tag, *rest = line.split()
            try:
                if tag == "v":
                    verts.append([float(x) for x in rest[:3]])
                    if len(rest) >= 6:
                        colors.append([float(x) for x in rest[3:6]])
                    if len(rest) < 3:
                        raise ValueError("vertex with fewer than 3 coordinates")
                elif tag == "f":
                    idx = []
                    for tok in rest:
                        k = int(tok.split("/")[0])
                        idx.append(k - 1 if k > 0 else len(verts) + k)
                    if len(idx) < 3:
                        raise ValueError("face with fewer than 3 vertices")
                    for a in range(1, len(idx) - 1):
                        faces.append([idx[0], idx[a], idx[a + 1]])
                        names.append(current)
                elif tag in ("o", "g"):
                    current = rest[0] if rest else ""
            except ValueError as e:
                raise SceneFileError(f"{path}:{n}: malformed OBJ line {raw.strip()!r}: {e}") from e
    v = np.asarray(verts, np.float64).reshape(-1, 3)
    rgb = None
    if colors and len(colors) == len(verts):
        c = np.asarray(colors)
        rgb = np.clip(np.round(c * 255 if c.max() <= 1.0 else c), 0, 255).astype(np.uint8)
    return v, np.asarray(faces, np.int64).reshape(-1, 3), names, rgb


def _label_of(name: str) -> int:
    m = NODE_RE.match(name or "")
    return int(m.group(1)) if m else -1


def _convert_up(v: np.ndarray, up: str) -> np.ndarray:
    return v @ Y_TO_Z.T if up == "y" else v


def load_scene_mesh(path: str | os.PathLike, up: str = "auto",
                    semantic_txt: str | os.PathLike | None = None) -> SceneMesh:
    """Load a GLB/GLTF, PLY or OBJ file as a z-up :class:`SceneMesh` (see the module docstring).

    up: "auto" (GLB/GLTF are y-up, PLY/OBJ z-up), "y" (convert from y-up) or "z" (as stored).
    semantic_txt: an HM3D semantic annotation file mapping the mesh's colours (per vertex, per
    face, or texels of a semantic texture atlas) to instance ids.
    """
    path = os.fspath(path)
    if up not in ("auto", "y", "z"):
        raise ValueError(f"up={up!r}: must be 'auto', 'y' or 'z'")
    if not os.path.isfile(path):
        raise SceneFileError(f"{path}: no such file")
    ext = os.path.splitext(path)[1].lower()
    if ext not in (".glb", ".gltf", ".ply", ".obj"):
        raise SceneFileError(f"{path}: unsupported mesh format {ext!r} (expected .glb, .gltf, .ply or .obj)")
    instances: dict[int, dict] = {}
    texture = None
    if ext == ".obj":
        v, f, names, vrgb = _parse_obj(path)
        labels = np.array([_label_of(n) for n in names], np.int32)
        rgb = vrgb[f[:, 0]] if vrgb is not None and len(f) else None
        stored_up = "z"
    else:
        v, f, labels, rgb, instances, stored_up, texture = _load_trimesh(path, ext)
    if len(f) == 0 or len(v) == 0:
        raise SceneFileError(f"{path}: the mesh has no triangles")
    if f.min() < 0 or f.max() >= len(v):
        raise SceneFileError(f"{path}: face indices out of range (0..{len(v) - 1})")
    if not np.all(np.isfinite(v)):
        raise SceneFileError(f"{path}: non-finite vertex coordinates")
    if semantic_txt is not None:
        if rgb is None:
            raise SceneFileError(f"{path}: no vertex, face or texture colours to match against "
                                 f"{os.fspath(semantic_txt)}")
        table = read_semantic_txt(semantic_txt)
        if texture is not None:
            _check_semantic_texels(path, texture)
            texture = None  # instance colours are labels, not what a person sees
        labels = _labels_of_colours(np.asarray(rgb), table)
        instances = {iid: {"category": cat} for iid, cat in table.values()}
    target_up = stored_up if up == "auto" else up
    v = _convert_up(v, target_up)
    return SceneMesh(v.astype(np.float32), f.astype(np.int32), labels.astype(np.int32),
                     None if rgb is None else rgb.astype(np.uint8), instances, path, texture)


def _check_semantic_texels(path: str, texture: MeshTexture) -> None:
    """Warn about textured faces of a semantic mesh whose texels near the corners differ from
    the centroid's (the centroid's colour labels the face)."""
    rows = np.flatnonzero(texture.face_image >= 0)
    if not len(rows):
        return
    _, agree = face_texels(texture, rows)
    bad = int((~agree).sum())
    if bad:
        log.warning("%s: %d of %d textured faces have texels of other colours near their "
                    "corners than at their centroid; each is labelled by its centroid's "
                    "colour", path, bad, len(rows))


def _labels_of_colours(rgb: np.ndarray, table: dict) -> np.ndarray:
    """Instance id i32 [F] of each face colour rgb [F, 3] in ``table`` ((r, g, b) -> (id,
    name)); -1 where the table has no such colour. One sorted lookup, no loop over faces."""
    pack = lambda c: (c[..., 0].astype(np.int64) << 16) | (c[..., 1].astype(np.int64) << 8) \
        | c[..., 2].astype(np.int64)
    if not table:
        return np.full(len(rgb), -1, np.int32)
    keys = pack(np.array(list(table), np.int64))
    ids = np.array([v[0] for v in table.values()], np.int32)
    order = np.argsort(keys)
    keys, ids = keys[order], ids[order]
    want = pack(rgb)
    at = np.clip(np.searchsorted(keys, want), 0, len(keys) - 1)
    return np.where(keys[at] == want, ids[at], -1).astype(np.int32)


def _load_trimesh(path: str, ext: str):
    import trimesh

    try:
        loaded = trimesh.load(path, force="scene", process=False)
    except Exception as e:
        raise SceneFileError(f"{path}: cannot read {ext[1:].upper()} file: {e}") from e
    meta = dict(getattr(loaded, "metadata", {}) or {})
    verts, faces, labels, colors = [], [], [], []
    images: list[np.ndarray] = []
    image_index: dict[int, int] = {}
    face_image, face_uv = [], []
    undecoded = 0
    have_rgb = True
    base = 0
    ply_labels = None
    for node in sorted(loaded.graph.nodes_geometry, key=lambda n: (_label_of(n) < 0, _label_of(n), n)):
        T, gname = loaded.graph[node]
        geom = loaded.geometry[gname]
        if not hasattr(geom, "faces") or len(geom.faces) == 0:
            continue
        v = np.asarray(geom.vertices, np.float64)
        v = v @ np.asarray(T)[:3, :3].T + np.asarray(T)[:3, 3]
        f = np.asarray(geom.faces, np.int64)
        lab = _label_of(node)
        if lab < 0:
            lab = _label_of(gname)
        if ext == ".ply":
            ply_labels = _ply_face_labels(geom, len(f))
        labels.append(np.full(len(f), lab, np.int32) if ply_labels is None else ply_labels)
        tex = _texture_of(path, geom, images, image_index)
        if tex is None:
            if getattr(geom.visual, "kind", None) == "texture" and \
                    getattr(geom.visual, "uv", None) is not None:
                undecoded += len(f)  # UVs, but no image that could be read
            c = _face_colors_from_vertices(geom)
            tex = (np.full(len(f), -1, np.int32), np.zeros((len(f), 3, 2), np.float32))
        else:
            c = np.zeros((len(f), 3), np.uint8)  # filled from the texture below
        if c is None:
            have_rgb = False
        colors.append(c)
        face_image.append(tex[0])
        face_uv.append(tex[1])
        verts.append(v)
        faces.append(f + base)
        base += len(v)
    if not faces:
        raise SceneFileError(f"{path}: the file holds no triangle geometry")
    if undecoded:
        log.warning("%s: %d faces have UVs but no base-colour image that could be decoded "
                    "(Basis Universal / KTX2 textures are not read); they render untextured",
                    path, undecoded)
    info = meta.get("acejax") if isinstance(meta.get("acejax"), dict) else {}
    stored_up = info.get("up", "y" if ext in (".glb", ".gltf") else "z")
    instances = {}
    for k, a in (info.get("instances") or {}).items():
        try:
            instances[int(k)] = dict(a)
        except (TypeError, ValueError) as e:
            raise SceneFileError(f"{path}: malformed acejax instance table entry {k!r}") from e
    texture = None
    if images:
        texture = MeshTexture(tuple(images), np.concatenate(face_image),
                              np.concatenate(face_uv, 0))
        textured = np.flatnonzero(texture.face_image >= 0)
        if not have_rgb:  # untextured parts without colours get the base grey
            colors = [np.full((len(f), 3), UNCOLOURED_RGB, np.uint8) if c is None else c
                      for c, f in zip(colors, face_image)]
            have_rgb = True
    rgb = np.concatenate(colors, 0) if have_rgb else None
    if texture is not None:
        rgb[textured] = sample_faces(texture, textured, CENTROID)
    return (np.concatenate(verts, 0), np.concatenate(faces, 0), np.concatenate(labels, 0), rgb, instances,
            stored_up, texture)


def _ply_face_labels(geom, n_faces: int) -> np.ndarray | None:
    raw = (getattr(geom, "metadata", {}) or {}).get("_ply_raw") or {}
    data = (raw.get("face") or {}).get("data") or {}
    for name in PLY_LABEL_FIELDS:
        if name in data:
            lab = np.asarray(data[name]).reshape(-1)
            if len(lab) == n_faces:
                return lab.astype(np.int32)
    return None


def describe_mesh(mesh: SceneMesh) -> str:
    """One-line JSON summary (counts, labelled fraction, bounds) for logs."""
    lo, hi = mesh.vertices.min(0), mesh.vertices.max(0)
    return json.dumps({"vertices": int(len(mesh.vertices)), "faces": mesh.num_faces,
                       "labelled_faces": int((mesh.face_instance >= 0).sum()),
                       "instances": int(len(np.unique(mesh.face_instance[mesh.face_instance >= 0]))),
                       "bounds": [lo.round(3).tolist(), hi.round(3).tolist()]})
