"""Render keys: images named by the camera that takes them, re-rendered on demand.

Memories store camera poses, not pixels (DESIGN.md "Rendering"); a VLM request names its
images by a *render key* (``ImageRef.render_key``), and a backend turns the key back into an
image: the OpenAI backend into pixels, the simulated VLM into pixels *and* the instance ids
and depth of exactly those pixels.

Canonical encoding (one line, fields in this order, ``crop`` optional)::

    view/1 scene=<id> x=<m> y=<m> z=<m> yaw=<deg> pitch=<deg> hfov=<deg> size=<W>x<H>
           [crop=<x0>,<y0>,<x1>,<y1>]

- ``x, y``: camera position (world metres, z up); ``z``: camera height above the floor.
- ``yaw``: heading about +z from +x, degrees, normalised to (-180, 180]; ``pitch``: tilt,
  negative looks down (the paper's camera: -30); ``hfov``: horizontal field of view.
- ``size``: the source camera's resolution W x H (the paper's 1280 x 1280).
- ``crop``: a sub-window of that image in normalised coordinates of its pixel *edges*: the
  crop covers pixel columns [x0·W, x1·W) and rows [y0·H, y1·H); Crop+ (Eq. 8) of grid cell r
  is ``regions.crop_plus_bounds`` divided by (W, H).

Values are rounded when a key is built (positions to 0.1 mm, angles to 0.001°, crop to 1e-6),
so a key names exactly the camera it renders and equal cameras give equal strings.

:class:`SceneRenderer` holds the houses (packed once into one device ``BoxScene``, or given as
the run's packed geometry: a Warp ``MeshScene`` for mesh scenes, rendered by
``acejax.render.mesh``) and renders many keys in one device call per image shape, at prompt
resolution by default (``images.prompt_shape``: longer side 360). A crop is rendered by its own
camera (same pose, intrinsics narrowed to the window), so Crop+ of a 1280² source shows the
detail a crop of the real 1280² image shows after resizing to 360. When the source has fewer
pixels than the prompt image (a 128² key), the image is rendered at the source's resolution and
scaled up (nearest for ids/depth, linear for colour): scaling adds no detail, and
``RenderedView.source_scale`` (< 1) says so.
"""

from __future__ import annotations

import functools
import hashlib
import math
import re
import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

import cv2
import jax
import numpy as np

from acejax.config import CameraConfig
from acejax.perception.errors import RequestError
from acejax.perception.images import PROMPT_SIZE, prompt_shape
from acejax.perception.regions import CROP_PLUS_SCALE, crop_plus_bounds
from acejax.render.box import render_boxes
from acejax.render.camera import camera_pose
from acejax.render.types import BoxScene, pack_scenes
from acejax.world.types import House

KEY_PREFIX = "view/1"
_SCENE_RE = re.compile(r"^[A-Za-z0-9_.:/+-]+$")
_KEY_RE = re.compile(
    r"^view/1 scene=(?P<scene>\S+) x=(?P<x>\S+) y=(?P<y>\S+) z=(?P<z>\S+) yaw=(?P<yaw>\S+) "
    r"pitch=(?P<pitch>\S+) hfov=(?P<hfov>\S+) size=(?P<w>\d+)x(?P<h>\d+)"
    r"(?: crop=(?P<crop>\S+))?$")
_POS_DEC, _ANG_DEC, _CROP_DEC = 4, 3, 6


class RenderKeyError(RequestError):
    """A render key is malformed or names an unknown scene; the message quotes the key."""


def _fmt(v: float, dec: int) -> str:
    s = f"{v:.{dec}f}"
    return s[1:] if s.startswith("-") and float(s) == 0.0 else s  # no "-0.000"


def _norm_yaw(deg: float) -> float:
    y = math.fmod(deg, 360.0)
    if y <= -180.0:
        y += 360.0
    elif y > 180.0:
        y -= 360.0
    return round(y, _ANG_DEC) if round(y, _ANG_DEC) != -180.0 else 180.0


@dataclass(frozen=True)
class RenderKey:
    """One camera (and optional crop) of one scene; see the module docstring for units."""

    scene: str
    x: float
    y: float
    z: float
    yaw_deg: float
    pitch_deg: float
    hfov_deg: float
    width: int
    height: int
    crop: tuple[float, float, float, float] | None = None

    def __post_init__(self):
        if not isinstance(self.scene, str) or not _SCENE_RE.match(self.scene):
            raise RenderKeyError(f"RenderKey.scene={self.scene!r}: need letters, digits or "
                                 "_.:/+- (no spaces)")
        vals = (self.x, self.y, self.z, self.yaw_deg, self.pitch_deg, self.hfov_deg)
        if not all(math.isfinite(float(v)) for v in vals):
            raise RenderKeyError(f"RenderKey {self.scene!r}: non-finite pose {vals}")
        if not 0.0 < float(self.hfov_deg) < 180.0:
            raise RenderKeyError(f"RenderKey.hfov_deg={self.hfov_deg}: must be in (0, 180)")
        if not -90.0 < float(self.pitch_deg) < 90.0:
            raise RenderKeyError(f"RenderKey.pitch_deg={self.pitch_deg}: must be in (-90, 90)")
        if int(self.width) < 1 or int(self.height) < 1:
            raise RenderKeyError(f"RenderKey.size={self.width}x{self.height}: must be >= 1")
        set_ = lambda k, v: object.__setattr__(self, k, v)
        set_("x", round(float(self.x), _POS_DEC))
        set_("y", round(float(self.y), _POS_DEC))
        set_("z", round(float(self.z), _POS_DEC))
        set_("yaw_deg", _norm_yaw(float(self.yaw_deg)))
        set_("pitch_deg", round(float(self.pitch_deg), _ANG_DEC))
        set_("hfov_deg", round(float(self.hfov_deg), _ANG_DEC))
        set_("width", int(self.width))
        set_("height", int(self.height))
        if self.crop is not None:
            c = tuple(round(float(v), _CROP_DEC) for v in self.crop)
            if len(c) != 4 or not all(0.0 <= v <= 1.0 for v in c) or not (
                    c[0] < c[2] and c[1] < c[3]):
                raise RenderKeyError(f"RenderKey.crop={self.crop!r}: need 0 <= x0 < x1 <= 1 "
                                     "and 0 <= y0 < y1 <= 1")
            set_("crop", None if c == (0.0, 0.0, 1.0, 1.0) else c)

    # ----------------------------------------------------------------- building

    @staticmethod
    def from_pose(scene: str, xy, yaw_rad: float, camera: CameraConfig | None = None, *,
                  width: int | None = None, height: int | None = None,
                  crop=None) -> "RenderKey":
        """The key of the agent camera ``camera`` (height, tilt, HFOV) at ``xy`` facing
        ``yaw_rad``; ``width``/``height`` default to the camera's resolution."""
        cam = camera or CameraConfig()
        return RenderKey(scene, float(xy[0]), float(xy[1]), cam.height_m,
                         math.degrees(float(yaw_rad)), cam.tilt_deg, cam.hfov_deg,
                         width or cam.width, height or cam.height, crop)

    def with_crop(self, box) -> "RenderKey":
        """This camera with crop ``box`` (x0, y0, x1, y1) relative to the *uncropped* image."""
        return RenderKey(self.scene, self.x, self.y, self.z, self.yaw_deg, self.pitch_deg,
                         self.hfov_deg, self.width, self.height, None if box is None else box)

    def crop_plus(self, cell: int, scale: float = CROP_PLUS_SCALE) -> "RenderKey":
        """Crop+ (Eq. 8) of grid cell ``cell`` of the uncropped image."""
        x0, y0, x1, y1 = crop_plus_bounds(cell, self.width, self.height, scale)
        return self.with_crop((x0 / self.width, y0 / self.height, x1 / self.width,
                               y1 / self.height))

    def crop_around(self, box, margin: float = 0.25, min_side: float = 0.1) -> "RenderKey":
        """A square crop (in source pixels) around ``box`` (x0, y0, x1, y1), normalised in the
        uncropped image: the box grown by ``margin`` of its size on every side, at least
        ``min_side`` of the image, shifted inside the image (object crops for Eq. 9-10)."""
        x0, y0, x1, y1 = (float(v) for v in box)
        if not (0.0 <= x0 <= x1 <= 1.0 and 0.0 <= y0 <= y1 <= 1.0):
            raise RenderKeyError(f"crop_around: box {box!r} must satisfy 0 <= x0 <= x1 <= 1, "
                                 "0 <= y0 <= y1 <= 1")
        W, H = self.width, self.height
        side = max((x1 - x0) * W, (y1 - y0) * H) * (1.0 + 2.0 * margin)
        side = min(max(side, min_side * min(W, H)), float(min(W, H)))
        cx, cy = (x0 + x1) / 2.0 * W, (y0 + y1) / 2.0 * H
        px0 = min(max(cx - side / 2.0, 0.0), W - side)
        py0 = min(max(cy - side / 2.0, 0.0), H - side)
        return self.with_crop((px0 / W, py0 / H, (px0 + side) / W, (py0 + side) / H))

    # ----------------------------------------------------------------- encoding

    def encode(self) -> str:
        s = self.__dict__.get("_text")  # a key is immutable: its text is formatted once
        if s is None:
            s = (f"{KEY_PREFIX} scene={self.scene} x={_fmt(self.x, _POS_DEC)} "
                 f"y={_fmt(self.y, _POS_DEC)} z={_fmt(self.z, _POS_DEC)} "
                 f"yaw={_fmt(self.yaw_deg, _ANG_DEC)} pitch={_fmt(self.pitch_deg, _ANG_DEC)} "
                 f"hfov={_fmt(self.hfov_deg, _ANG_DEC)} size={self.width}x{self.height}")
            if self.crop is not None:
                s += " crop=" + ",".join(_fmt(v, _CROP_DEC) for v in self.crop)
            object.__setattr__(self, "_text", s)
        return s

    def __str__(self) -> str:
        return self.encode()

    @staticmethod
    def parse(text: str) -> "RenderKey":
        """Inverse of :meth:`encode`; raises :class:`RenderKeyError` naming the key."""
        if isinstance(text, RenderKey):
            return text
        if not isinstance(text, str):
            raise RenderKeyError(f"render key {text!r}: not a string")
        return _parse_text(text)

    # ----------------------------------------------------------------- geometry

    @property
    def yaw_rad(self) -> float:
        return math.radians(self.yaw_deg)

    @property
    def box(self) -> tuple[float, float, float, float]:
        return self.crop if self.crop is not None else (0.0, 0.0, 1.0, 1.0)

    def native_shape(self) -> tuple[int, int]:
        """(height, width) in source pixels of the image this key names (crop applied)."""
        x0, y0, x1, y1 = self.box
        return (max(1, int(round((y1 - y0) * self.height))),
                max(1, int(round((x1 - x0) * self.width))))

    def output_shape(self, size: int | None = PROMPT_SIZE) -> tuple[int, int]:
        """(height, width) of the image handed out: prompt shape, or native for size=None."""
        h, w = self.native_shape()
        return (h, w) if size is None else prompt_shape(h, w, size)

    def render_shape(self, size: int | None = PROMPT_SIZE) -> tuple[int, int]:
        """(height, width) actually rendered: the output shape, but never more pixels than the
        source has (a coarser source is rendered at its own size and scaled up)."""
        oh, ow = self.output_shape(size)
        nh, nw = self.native_shape()
        return (oh, ow) if nw >= ow else (nh, nw)

    def K(self, out_h: int, out_w: int) -> np.ndarray:
        """Intrinsics [3, 3] float64 of this key's image rendered at out_w x out_h.

        Pixel centres are integers (``acejax.render.camera``); the window [x0·W, x1·W) of the
        source maps onto [-0.5, out_w - 0.5), so a crop at its native size samples exactly the
        source's pixel centres."""
        W, H = self.width, self.height
        f = (W / 2.0) / math.tan(math.radians(self.hfov_deg) / 2.0)
        cx, cy = (W - 1) / 2.0, (H - 1) / 2.0
        x0, y0, x1, y1 = self.box
        sx, sy = out_w / ((x1 - x0) * W), out_h / ((y1 - y0) * H)
        return np.array([[f * sx, 0.0, (cx - x0 * W + 0.5) * sx - 0.5],
                         [0.0, f * sy, (cy - y0 * H + 0.5) * sy - 0.5],
                         [0.0, 0.0, 1.0]])

    def T_c2w(self) -> np.ndarray:
        """Camera-to-world pose [4, 4] float32 (``acejax.render.camera.camera_pose``)."""
        return np.asarray(_camera_poses(np.array([self.x, self.y], np.float32),
                                        np.float32(self.yaw_rad), self.z, self.pitch_deg))


@functools.lru_cache(maxsize=1 << 16)
def _parse_text(text: str) -> RenderKey:
    """:meth:`RenderKey.parse` of a string (keys are immutable, so a parsed key is shared: the
    host parses the same few thousand keys of a run many times)."""
    m = _KEY_RE.match(text)
    if m is None:
        raise RenderKeyError(f"render key {text!r}: not of the form '{KEY_PREFIX} scene=... "
                             "x=... y=... z=... yaw=... pitch=... hfov=... size=WxH "
                             "[crop=x0,y0,x1,y1]'")
    try:
        num = {k: float(m.group(k)) for k in ("x", "y", "z", "yaw", "pitch", "hfov")}
        crop = None
        if m.group("crop") is not None:
            crop = tuple(float(v) for v in m.group("crop").split(","))
            if len(crop) != 4:
                raise ValueError("crop needs 4 numbers")
    except ValueError as e:
        raise RenderKeyError(f"render key {text!r}: bad number ({e})") from None
    return RenderKey(m.group("scene"), num["x"], num["y"], num["z"], num["yaw"],
                     num["pitch"], num["hfov"], int(m.group("w")), int(m.group("h")), crop)


def parse_key(key: str | RenderKey) -> RenderKey:
    return key if isinstance(key, RenderKey) else RenderKey.parse(key)


@dataclass(frozen=True, eq=False)
class RenderedView:
    """One rendered key.

    rgb [h, w, 3] uint8, depth [h, w] float32 (z-depth metres, 0 = no hit), instance [h, w]
    int32 (-1 = none), at the output shape; K [3, 3] float32 the intrinsics of that image,
    T_c2w [4, 4] float32; source_scale = rendered width / output width (1 unless a coarse
    source was scaled up).
    """

    key: str
    rgb: np.ndarray
    depth: np.ndarray
    instance: np.ndarray
    K: np.ndarray
    T_c2w: np.ndarray
    source_scale: float


# One compiled program per (batch bucket, height, tilt): called eagerly, camera_pose dispatched
# a dozen small ops per render call, compiled anew for every new row count.
_camera_poses = jax.jit(camera_pose, static_argnums=(2, 3))


@jax.jit
def _scale_up(inst: jax.Array, depth: jax.Array, r: jax.Array, q: jax.Array):
    """Nearest-neighbour lookup per image: out[b, i, j] = a[b, r[b, i], q[b, j]] for instance
    i32 and depth f32 [nb, h, w], rows r i32 [nb, oh] and columns q i32 [nb, ow]."""
    pick = jax.vmap(lambda a, rr, qq: a[rr[:, None], qq[None, :]])
    return pick(inst, r, q), pick(depth, r, q)


@jax.jit
def _first_view(inst: jax.Array, depth: jax.Array):
    """[nb, H, W] of the one view of instance and depth [nb, 1, H, W]: one program, where two
    eager slices would compile two per shape."""
    return inst[:, 0], depth[:, 0]


def _bucket(n: int) -> int:
    """Batch sizes are padded to powers of two so few programs get compiled."""
    return 1 << max(0, (n - 1).bit_length())


def _calls(members: list, step: int, pad: bool) -> list[list]:
    """``members`` cut into device calls of ``step``; with ``pad=False`` the rest goes in
    calls of descending powers of two, each its own bucket (:func:`_bucket`)."""
    full = len(members) - len(members) % step
    out = [members[c:c + step] for c in range(0, full, step)]
    rest = members[full:]
    while rest:
        n = len(rest) if pad else 1 << (len(rest).bit_length() - 1)
        out.append(rest[:n])
        rest = rest[n:]
    return out


class SceneRenderer:
    """Renders render keys of a set of houses (host side; one device call per image shape).

    Args:
        houses: scene id -> House (ids as render keys name them).
        cache_size: rendered views kept (LRU; a 360² view is about 1.4 MB).
        k_max: box capacity of the packed scenes (default: the largest house, rounded up).
        geometry: the scenes already packed for a renderer, scene s = the s-th of ``houses``:
            a ``BoxScene`` or a ``acejax.render.mesh.MeshScene`` (``SceneBank.geometry``; mesh
            scenes must come this way, their houses' boxes are only instance bounds). None:
            pack the houses' boxes.
        min_batch, max_batch: batch bounds of one device call: batches are padded to powers
            of two (at least ``min_batch``, so few programs are compiled) and larger groups are
            split into calls of ``max_batch`` (rounded up to a power of two).
    """

    def __init__(self, houses: Mapping[str, House], *, cache_size: int = 64,
                 k_max: int | None = None, min_batch: int = 1,
                 max_batch: int = 64, geometry=None):
        if not houses:
            raise RenderKeyError("SceneRenderer: needs at least one house")
        for sid in houses:
            if not isinstance(sid, str) or not _SCENE_RE.match(sid):
                raise RenderKeyError(f"SceneRenderer: scene id {sid!r} cannot appear in a key")
        if cache_size < 0:
            raise RenderKeyError(f"SceneRenderer.cache_size={cache_size}: must be >= 0")
        self.houses = dict(houses)
        self.scene_ids = tuple(self.houses)
        self._index = {s: i for i, s in enumerate(self.scene_ids)}
        if geometry is None:
            geometry = pack_scenes([self.houses[s].boxes for s in self.scene_ids], k_max=k_max)
        if geometry.num_scenes != len(self.scene_ids):
            raise RenderKeyError(f"SceneRenderer: geometry holds {geometry.num_scenes} scenes "
                                 f"for {len(self.scene_ids)} houses")
        self.scene = geometry
        if min_batch < 1:
            raise RenderKeyError(f"SceneRenderer.min_batch={min_batch}: must be >= 1")
        if max_batch < min_batch:
            raise RenderKeyError(f"SceneRenderer.max_batch={max_batch}: must be >= min_batch")
        self.min_batch = int(min_batch)
        self.max_batch = _bucket(int(max_batch))
        self.cache_size = int(cache_size)
        self._cache: OrderedDict[tuple[str, int | None], RenderedView] = OrderedDict()
        self._lock = threading.Lock()
        self._appearance: dict[str, str] = {}
        self.device_calls = 0
        self.rendered = 0
        self.hits = 0

    def house(self, scene: str) -> House:
        try:
            return self.houses[scene]
        except KeyError:
            raise RenderKeyError(f"scene {scene!r}: not held by this renderer "
                                 f"(known: {list(self.scene_ids)[:8]}...)") from None

    def appearance(self, scene: str) -> str:
        """sha256 (16 hex) of everything a colour render of ``scene`` depends on besides the
        pose: its geometry and its colours (boxes' colours; a mesh's vertices, face colours,
        UVs and the texels of the images its faces use). A backend that is shown pixels keys
        its cached replies by it, so a scan whose textures change is asked again."""
        with self._lock:
            done = self._appearance.get(scene)
        if done is not None:
            return done
        s = self._index.get(scene)
        if s is None:
            self.house(scene)  # raises RenderKeyError naming the scene
        g, d = self.scene, hashlib.sha256()
        if isinstance(g, BoxScene):
            b = self.houses[scene].boxes
            parts = [b.lo, b.hi, b.rgb]
        else:
            off = np.asarray(g.face_offset)
            lo, hi = int(off[s]), int(off[s + 1]) if s + 1 < len(off) else len(g.face_rgb)
            fi = np.asarray(g.face_image[lo:hi])
            info = np.asarray(g.image_info)
            parts = [str(self.houses[scene].extras.get("geometry_digest", "")).encode(),
                     np.asarray(g.face_rgb[lo:hi]), fi, np.asarray(g.face_uv[lo:hi])]
            for k in np.unique(fi[fi >= 0]):
                t0, w, h = (int(x) for x in info[k])
                parts.append(np.asarray(g.texels[t0:t0 + w * h]))
        for a in parts:
            d.update(a if isinstance(a, bytes) else np.ascontiguousarray(a).tobytes())
        out = d.hexdigest()[:16]
        with self._lock:
            self._appearance[scene] = out
        return out

    def render(self, keys: Iterable[str | RenderKey],
               size: int | None = PROMPT_SIZE) -> list[RenderedView]:
        """Views of ``keys`` (in order) at prompt resolution ``size`` (None: native size).
        Keys not in the cache are rendered together, one device call per output shape (as
        :meth:`render_on_device`: a coarser source fills the corner of an output-sized
        image, so crops of every size share one program)."""
        parsed = [parse_key(k) for k in keys]
        for k in parsed:
            if k.scene not in self._index:
                raise RenderKeyError(f"render key {k.encode()!r}: unknown scene {k.scene!r}")
        strs = [k.encode() for k in parsed]
        out: dict[str, RenderedView] = {}
        with self._lock:
            for s in strs:
                v = self._cache.get((s, size))
                if v is not None:
                    self._cache.move_to_end((s, size))
                    out[s] = v
                    self.hits += 1
        todo: dict[str, RenderKey] = {}
        for s, k in zip(strs, parsed):
            if s not in out:
                todo.setdefault(s, k)
        groups: dict[tuple[int, int], list[str]] = {}
        for s, k in todo.items():
            groups.setdefault(k.output_shape(size), []).append(s)
        for (oh, ow), members in groups.items():
            for c in range(0, len(members), self.max_batch):
                chunk = members[c:c + self.max_batch]
                for s, view in zip(chunk, self._render_group([todo[s] for s in chunk], oh, ow,
                                                             size)):
                    out[s] = view
        with self._lock:
            for s in todo:
                self._cache[(s, size)] = out[s]
                self._cache.move_to_end((s, size))
            while len(self._cache) > self.cache_size:
                self._cache.popitem(last=False)
        return [out[s] for s in strs]

    def prefetch(self, keys: Iterable[str | RenderKey], size: int | None = PROMPT_SIZE) -> None:
        """Render ``keys`` into the cache in one batch (e.g. before a step's requests)."""
        self.render(keys, size)

    def rgb(self, key: str | RenderKey) -> np.ndarray:
        """Pixels of one key at prompt resolution: the ``render`` callable of
        ``OpenAIBackend``."""
        return self.render([key])[0].rgb

    def render_on_device(self, keys: Sequence[str | RenderKey], size: int | None = PROMPT_SIZE,
                         chunk: int | None = None, pad: bool = True):
        """Depth and instance buffers of ``keys`` left on the device, for consumers that
        reduce them there (the simulated VLM's pixel statistics): yields, per device call,
        (indices into ``keys`` (n of them), instance i32 [nb, h, w], depth f32 [nb, h, w] at
        the output shape (a coarse source scaled up by nearest neighbour, as :meth:`render`),
        K f32 [nb, 3, 3] of the output shape, source scales [n]), the batch padded to nb, a
        power of two, with copies of its first view. ``chunk``: keys per call (default
        ``max_batch``), so the host can work on one call's results while the next renders.
        ``pad=False`` renders what is left after the full chunks in calls of descending powers
        of two (13 keys: 8, 4, 1) instead of one padded call, for a device where a padded
        view costs as much as a real one (a CPU); the programs are the same ones. Not cached.

        One device program serves each output shape: a source coarser than its output (a
        small crop) is rendered into the top-left corner of an output-sized image with its own
        intrinsics, whose pixels there are exactly the source's, and scaled up from there.
        Programs per source size instead would grow with every crop size a long run meets
        (each compiled program also holds memory maps, which a process has a limited number
        of)."""
        parsed = [parse_key(k) for k in keys]
        for k in parsed:
            if k.scene not in self._index:
                raise RenderKeyError(f"render key {k.encode()!r}: unknown scene {k.scene!r}")
        groups: dict[tuple, list[int]] = {}
        for i, k in enumerate(parsed):
            groups.setdefault(k.output_shape(size), []).append(i)
        step = min(chunk or self.max_batch, self.max_batch)
        for (oh, ow), members in groups.items():
            for rows in _calls(members, step, pad):
                group = [parsed[i] for i in rows]
                shapes = [k.render_shape(size) for k in group]
                bh = max(oh, max(h for h, _ in shapes))
                bw = max(ow, max(w for _, w in shapes))
                obs = self._render_obs(group, bh, bw, False, source_shapes=shapes)
                inst, depth = _first_view(obs.instance, obs.depth)
                if (bh, bw) != (oh, ow) or any(sh != (oh, ow) for sh in shapes):
                    nb = inst.shape[0]
                    r = np.zeros((nb, oh), np.int32)
                    q = np.zeros((nb, ow), np.int32)
                    for j, (rh, rw) in enumerate(shapes):  # nearest: ids stay ids
                        r[j] = np.minimum(((np.arange(oh) + 0.5) * rh / oh).astype(np.int64),
                                          rh - 1)
                        q[j] = np.minimum(((np.arange(ow) + 0.5) * rw / ow).astype(np.int64),
                                          rw - 1)
                    r[len(rows):], q[len(rows):] = r[0], q[0]
                    inst, depth = _scale_up(inst, depth, r, q)
                K = np.stack([k.K(oh, ow) for k in group]).astype(np.float32)
                K = np.concatenate([K, np.repeat(K[:1], inst.shape[0] - len(rows), 0)])
                yield rows, inst, depth, K, [rw / ow for _, rw in shapes]

    def _render_obs(self, keys: Sequence[RenderKey], rh: int, rw: int, rgb: bool,
                    source_shapes: Sequence[tuple[int, int]] | None = None):
        """One device call: Obs [nb, 1] of ``keys`` at rh x rw, padded to a power of two
        (nb >= n). ``source_shapes``: per key the (h, w) its intrinsics are for (default rh x
        rw); a smaller one fills the image's top-left corner."""
        n = len(keys)
        nb = max(_bucket(n), _bucket(self.min_batch))
        T = np.zeros((nb, 1, 4, 4), np.float32)
        K = np.zeros((nb, 1, 3, 3), np.float32)
        idx = np.zeros((nb,), np.int32)
        by_cam: dict[tuple[float, float], list[int]] = {}
        for i, k in enumerate(keys):
            by_cam.setdefault((k.z, k.pitch_deg), []).append(i)
            K[i, 0] = k.K(*(source_shapes[i] if source_shapes else (rh, rw)))
            idx[i] = self._index[k.scene]
        for (z, pitch), rows in by_cam.items():  # camera_pose takes height and tilt as scalars
            xy = np.zeros((nb, 2), np.float32)
            yaw = np.zeros((nb,), np.float32)
            xy[:len(rows)] = [[keys[i].x, keys[i].y] for i in rows]
            yaw[:len(rows)] = [keys[i].yaw_rad for i in rows]
            T[rows, 0] = np.asarray(_camera_poses(xy, yaw, z, pitch))[:len(rows)]
        T[n:] = T[0]
        K[n:] = K[0]
        if isinstance(self.scene, BoxScene):
            obs = render_boxes(self.scene, *jax.device_put((idx, T, K)), width=rw, height=rh,
                               rgb=rgb)
        else:
            from acejax.render.mesh import render_mesh
            obs = render_mesh(self.scene, *jax.device_put((idx, T, K)), width=rw, height=rh)
        with self._lock:
            self.device_calls += 1
            self.rendered += n
        return obs

    def _render_group(self, keys: Sequence[RenderKey], oh: int, ow: int,
                      size: int | None) -> list[RenderedView]:
        """Views of keys of one output shape oh x ow: one device call at that shape, each
        key's render shape in its top-left corner, scaled up where that is smaller."""
        n = len(keys)
        shapes = [k.render_shape(size) for k in keys]
        obs = self._render_obs(keys, oh, ow, True, source_shapes=shapes)
        T = np.asarray(obs.T_c2w)
        rgb = np.asarray(obs.rgb[:n, 0])
        depth = np.asarray(obs.depth[:n, 0])
        inst = np.asarray(obs.instance[:n, 0])
        views = []
        for i, k in enumerate(keys):
            rh, rw = shapes[i]
            r, d, ins = rgb[i, :rh, :rw], depth[i, :rh, :rw], inst[i, :rh, :rw]
            if (oh, ow) != (rh, rw):
                r = cv2.resize(r, (ow, oh), interpolation=cv2.INTER_LINEAR)
                rows = np.minimum(((np.arange(oh) + 0.5) * rh / oh).astype(np.int64), rh - 1)
                cols = np.minimum(((np.arange(ow) + 0.5) * rw / ow).astype(np.int64), rw - 1)
                d, ins = d[rows][:, cols], ins[rows][:, cols]  # nearest: ids stay ids
            views.append(RenderedView(k.encode(), np.ascontiguousarray(r),
                                      np.ascontiguousarray(d, np.float32),
                                      np.ascontiguousarray(ins, np.int32),
                                      k.K(oh, ow).astype(np.float32), T[i, 0].copy(),
                                      rw / ow))
        return views
