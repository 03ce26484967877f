"""Images attached to VLM requests: pixels or a render key, a caption and an overlay.

An :class:`ImageRef` carries either RGB pixels (uint8 [H, W, 3]) or a *render key*: a string
naming a camera pose / crop that a backend can re-render (memories store poses, not pixels;
DESIGN.md "Rendering"). Backends that send pictures (OpenAI) resolve render keys to pixels;
the simulated VLM renders the instance buffer for the same key.

Images go to prompts at the paper's prompt size (360 px, CameraConfig.prompt_size): the
longer side is scaled to that size, the aspect ratio kept, so a square view becomes 360x360.
:func:`prompt_shape` is the one rule every backend uses, so "apparent pixel area at prompt
resolution" means the same thing to the OpenAI backend and the simulated VLM.
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass, field
from functools import cached_property

import cv2
import numpy as np

from acejax.perception.errors import RequestError
from acejax.perception.regions import GRID, cell_bounds

PROMPT_SIZE = 360  # paper §V-A: images sent to VLM prompts are resized to 360x360


@dataclass(frozen=True)
class Overlay:
    """Marks drawn onto an image at prompt resolution, so the VLM can refer to them.

    grid: draw the 3x3 grid with cell numbers 0-8 (row-major from the top left; Eq. 7, 11).
    point: normalised image point (u, v) in [0, 1]^2 to mark (e.g. a proposed visual point).
    box: normalised box (x0, y0, x1, y1) in [0, 1] to outline.
    """

    grid: bool = False
    point: tuple[float, float] | None = None
    box: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        if self.point is not None:
            p = tuple(float(x) for x in self.point)
            if len(p) != 2 or not all(0.0 <= x <= 1.0 for x in p):
                raise RequestError(f"Overlay.point={self.point!r}: need (u, v) in [0, 1]")
            object.__setattr__(self, "point", p)
        if self.box is not None:
            b = tuple(float(x) for x in self.box)
            if len(b) != 4 or not all(0.0 <= x <= 1.0 for x in b) or b[0] > b[2] or b[1] > b[3]:
                raise RequestError(f"Overlay.box={self.box!r}: need x0<=x1, y0<=y1 in [0, 1]")
            object.__setattr__(self, "box", b)

    @property
    def empty(self) -> bool:
        return not self.grid and self.point is None and self.box is None

    def key_material(self) -> dict:
        return {"grid": self.grid, "point": self.point, "box": self.box}


@dataclass(frozen=True, eq=False)
class ImageRef:
    """One image of a request: ``pixels`` (uint8 [H, W, 3], RGB) xor ``render_key``.

    ``caption`` is the text label sent just before the image ("Snapshot 2"); ``overlay`` marks
    drawn at prompt resolution by picture-sending backends. Do not mutate ``pixels`` after
    building: the content key hashes them once."""

    pixels: np.ndarray | None = None
    render_key: str | None = None
    caption: str = ""
    overlay: Overlay = field(default_factory=Overlay)

    def __post_init__(self) -> None:
        if (self.pixels is None) == (self.render_key is None):
            raise RequestError("ImageRef: give exactly one of pixels and render_key")
        if self.pixels is not None:
            px = np.asarray(self.pixels)
            if px.dtype != np.uint8 or px.ndim != 3 or px.shape[2] != 3 or min(px.shape[:2]) < 1:
                raise RequestError(
                    f"ImageRef.pixels: need uint8 [H, W, 3], got {px.dtype} {px.shape}")
            object.__setattr__(self, "pixels", px)
        elif not isinstance(self.render_key, str) or not self.render_key:
            raise RequestError(f"ImageRef.render_key={self.render_key!r}: need a non-empty string")
        if not isinstance(self.overlay, Overlay):
            raise RequestError(f"ImageRef.overlay: need an Overlay, got {type(self.overlay)}")

    @cached_property
    def digest(self) -> str:
        """sha256 of the pixel bytes and shape, or of the render key."""
        h = hashlib.sha256()
        if self.pixels is not None:
            px = np.ascontiguousarray(self.pixels)
            h.update(b"pixels:" + repr(px.shape).encode())
            h.update(px.tobytes())
        else:
            h.update(b"render:" + self.render_key.encode())
        return h.hexdigest()

    def key_material(self) -> dict:
        """What identifies this image in a content key (JSON values only)."""
        src = ({"pixels": self.digest} if self.pixels is not None
               else {"render_key": self.render_key})
        return {**src, "caption": self.caption, "overlay": self.overlay.key_material()}

    def with_caption(self, caption: str) -> "ImageRef":
        return dataclasses.replace(self, caption=caption)

    def with_overlay(self, overlay: Overlay) -> "ImageRef":
        return dataclasses.replace(self, overlay=overlay)


def prompt_shape(height: int, width: int, size: int = PROMPT_SIZE) -> tuple[int, int]:
    """(height, width) of an image at prompt resolution: longer side -> ``size``, aspect kept."""
    if height < 1 or width < 1 or size < 1:
        raise RequestError(f"prompt_shape: bad sizes {(height, width, size)}")
    scale = size / max(height, width)
    return max(1, int(round(height * scale))), max(1, int(round(width * scale)))


def resize_for_prompt(pixels: np.ndarray, size: int = PROMPT_SIZE) -> np.ndarray:
    """uint8 [H, W, 3] -> uint8 [h, w, 3] at prompt resolution (area filter when shrinking)."""
    h, w = prompt_shape(pixels.shape[0], pixels.shape[1], size)
    if (h, w) == pixels.shape[:2]:
        return np.ascontiguousarray(pixels)
    interp = cv2.INTER_AREA if h < pixels.shape[0] else cv2.INTER_LINEAR
    return cv2.resize(np.ascontiguousarray(pixels), (w, h), interpolation=interp)


def draw_overlay(pixels: np.ndarray, overlay: Overlay) -> np.ndarray:
    """A copy of ``pixels`` (uint8 [H, W, 3], RGB) with the overlay's marks drawn on it."""
    out = np.ascontiguousarray(pixels).copy()
    if overlay.empty:
        return out
    h, w = out.shape[:2]
    thick = max(1, round(min(h, w) / 180))
    if overlay.grid:
        for c in range(1, GRID):
            x = int(round(c * w / GRID))
            y = int(round(c * h / GRID))
            # Dark outline under a light line stays visible on bright and dark scenes.
            cv2.line(out, (x, 0), (x, h - 1), (0, 0, 0), thick + 2)
            cv2.line(out, (x, 0), (x, h - 1), (255, 255, 255), thick)
            cv2.line(out, (0, y), (w - 1, y), (0, 0, 0), thick + 2)
            cv2.line(out, (0, y), (w - 1, y), (255, 255, 255), thick)
        scale = min(h, w) / 400.0
        for cell in range(GRID * GRID):
            x0, y0, _, _ = cell_bounds(cell, w, h)
            org = (x0 + 4 * thick, y0 + int(24 * scale) + 2 * thick)
            cv2.putText(out, str(cell), org, cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0),
                        thick + 2, cv2.LINE_AA)
            cv2.putText(out, str(cell), org, cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 0),
                        thick, cv2.LINE_AA)
    if overlay.point is not None:
        u, v = overlay.point
        centre = (int(round(u * (w - 1))), int(round(v * (h - 1))))  # Eq. 12
        r = max(3, round(min(h, w) / 60))
        cv2.circle(out, centre, r + thick, (0, 0, 0), -1)
        cv2.circle(out, centre, r, (255, 64, 0), -1)
    if overlay.box is not None:
        x0, y0, x1, y1 = overlay.box
        p0 = (int(round(x0 * (w - 1))), int(round(y0 * (h - 1))))
        p1 = (int(round(x1 * (w - 1))), int(round(y1 * (h - 1))))
        cv2.rectangle(out, p0, p1, (0, 0, 0), thick + 2)
        cv2.rectangle(out, p0, p1, (0, 128, 255), thick)
    return out


def encode_jpeg(pixels: np.ndarray, quality: int = 90) -> bytes:
    """JPEG bytes of an RGB uint8 image (OpenCV wants BGR)."""
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(np.ascontiguousarray(pixels), cv2.COLOR_RGB2BGR),
                           [int(cv2.IMWRITE_JPEG_QUALITY), int(quality)])
    if not ok:
        raise RequestError("encode_jpeg: OpenCV failed to encode the image")
    return buf.tobytes()
