"""Top-down map of a house (OpenCV): rooms coloured and labelled by type, navigable area shaded,
objects drawn as their boxes seen from above and labelled by category where there is room, doors,
and the start pose. Host-side; returns an RGB uint8 image, :func:`write_topdown` saves a PNG
atomically.
"""

from __future__ import annotations

import os
import tempfile

import cv2
import numpy as np

from acejax.world.navgrid import NavGrid, navgrid
from acejax.world.types import House

ROOM_COLORS: dict[str, tuple[int, int, int]] = {
    "living room": (246, 214, 170),
    "kitchen": (250, 240, 160),
    "bedroom": (190, 214, 246),
    "bathroom": (170, 234, 230),
    "hallway": (222, 222, 222),
    "dining room": (246, 196, 196),
    "office": (204, 236, 180),
    "closet": (226, 206, 240),
}
WALL = (48, 48, 52)
BACKGROUND = (250, 250, 250)
NAV_TINT = (90, 170, 90)
FONT = cv2.FONT_HERSHEY_SIMPLEX


class _Canvas:
    def __init__(self, lo, hi, px_per_m, pad_px=20):
        self.lo = np.asarray(lo, np.float64)
        self.s = float(px_per_m)
        self.pad = pad_px
        self.w = int(np.ceil((hi[0] - lo[0]) * px_per_m)) + 2 * pad_px
        self.h = int(np.ceil((hi[1] - lo[1]) * px_per_m)) + 2 * pad_px
        self.hi_y = float(hi[1])

    def px(self, x, y):
        """World xy → integer pixel (col, row); north (+y) is up."""
        return (int(round((x - self.lo[0]) * self.s)) + self.pad,
                int(round((self.hi_y - y) * self.s)) + self.pad)

    def rect(self, lo, hi):
        a = self.px(lo[0], hi[1])
        b = self.px(hi[0], lo[1])
        return a, (max(b[0] - 1, a[0]), max(b[1] - 1, a[1]))


def _text_size(text, scale):
    (tw, th), base = cv2.getTextSize(text, FONT, scale, 1)
    return tw, th + base


def render_topdown(house: House, nav: NavGrid | None = None, px_per_m: float = 40.0,
                   labels: bool = True) -> np.ndarray:
    """RGB uint8 image [H, W, 3] of ``house`` seen from above, north (+y) up."""
    nav = nav or navgrid(house)
    lo, hi = house.bounds
    cv = _Canvas(lo[:2], hi[:2], px_per_m)
    img = np.full((cv.h, cv.w, 3), BACKGROUND, np.uint8)
    insts = house.instances
    b = house.boxes
    cat = np.array([insts[i].category for i in b.instance])
    # room floors
    for r in house.rooms:
        a, c = cv.rect(r.lo, r.hi)
        cv2.rectangle(img, a, c, ROOM_COLORS.get(r.type, (230, 230, 230)), -1)
    for k in np.flatnonzero(cat == "floor"):  # door thresholds
        rid = insts[b.instance[k]].room_id
        a, c = cv.rect(b.lo[k], b.hi[k])
        cv2.rectangle(img, a, c, ROOM_COLORS.get(house.rooms[rid].type, (230, 230, 230)), -1)
    # navigable (reachable) area: a tint over the floor
    spec = nav.spec
    reach = nav.reachable
    mask = np.zeros((cv.h, cv.w), bool)
    ii, jj = np.nonzero(reach)
    for i, j in zip(ii, jj):
        x0 = spec.origin[0] + i * spec.cell_m
        y0 = spec.origin[1] + j * spec.cell_m
        a, c = cv.rect((x0, y0), (x0 + spec.cell_m, y0 + spec.cell_m))
        mask[max(a[1], 0):c[1] + 1, max(a[0], 0):c[0] + 1] = True
    tint = np.array(NAV_TINT, np.float32)
    img[mask] = (0.78 * img[mask] + 0.22 * tint).astype(np.uint8)
    # objects and walls, lowest top first so higher parts cover lower ones
    order = np.argsort(b.hi[:, 2], kind="stable")
    for k in order:
        c_ = cat[k]
        if c_ in ("floor", "ceiling"):
            continue
        a, c = cv.rect(b.lo[k], b.hi[k])
        if c_ == "wall":
            cv2.rectangle(img, a, c, WALL, -1)
            continue
        rgb = tuple(int(v) for v in b.rgb[k])
        cv2.rectangle(img, a, c, rgb, -1)
        if c[0] - a[0] >= 3 and c[1] - a[1] >= 3:
            edge = tuple(int(v * 0.55) for v in rgb)
            cv2.rectangle(img, a, c, edge, 1)
    # door leaves drawn bold so doorways read
    for inst in insts:
        if inst.category != "door":
            continue
        for k in inst.box_ids[:1]:
            a, c = cv.rect(b.lo[k], b.hi[k])
            color = (150, 90, 40) if inst.state == "open" else (200, 40, 40)
            cv2.rectangle(img, a, c, color, -1)
    # start pose
    sx, sy = cv.px(*house.start_xy)
    r = max(4, int(0.25 * px_per_m))
    cv2.circle(img, (sx, sy), r, (220, 30, 30), -1)
    ex = int(round(sx + 2.2 * r * np.cos(house.start_yaw)))
    ey = int(round(sy - 2.2 * r * np.sin(house.start_yaw)))
    cv2.arrowedLine(img, (sx, sy), (ex, ey), (220, 30, 30), 2, tipLength=0.4)
    if labels:
        _draw_labels(img, house, cv, px_per_m)
    return img


def render_grid_topdown(house: House, nav: NavGrid, px_per_m: float = 40.0) -> np.ndarray:
    """RGB uint8 image [H, W, 3] of a scene known only by its navigable grid (a mesh scan):
    floor cells light, obstacles on the floor dark, the reachable area tinted, the start
    marked; same canvas as :func:`render_topdown`, so :func:`draw_path` draws on it."""
    lo, hi = house.bounds
    cv = _Canvas(lo[:2], hi[:2], px_per_m)
    img = np.full((cv.h, cv.w, 3), BACKGROUND, np.uint8)
    spec = nav.spec
    colours = ((nav.floor & ~nav.navigable, WALL), (nav.navigable, (226, 226, 226)),
               (nav.reachable, (200, 226, 200)))
    for mask, colour in colours:
        for i, j in zip(*np.nonzero(mask)):
            x0 = spec.origin[0] + i * spec.cell_m
            y0 = spec.origin[1] + j * spec.cell_m
            a, c = cv.rect((x0, y0), (x0 + spec.cell_m, y0 + spec.cell_m))
            cv2.rectangle(img, a, c, colour, -1)
    sx, sy = cv.px(*house.start_xy)
    cv2.circle(img, (sx, sy), max(4, int(0.25 * px_per_m)), (220, 30, 30), -1)
    return img


def _draw_labels(img, house, cv, px_per_m):
    taken: list[tuple[int, int, int, int]] = []

    def free(r):
        return all(r[2] < q[0] or q[2] < r[0] or r[3] < q[1] or q[3] < r[1] for q in taken)

    def put(text, cx, cy, scale, color, bg=None, force=False):
        tw, th = _text_size(text, scale)
        r = (cx - tw // 2 - 1, cy - th // 2 - 1, cx + tw // 2 + 1, cy + th // 2 + 1)
        if not force and not free(r):
            return False
        if bg is not None:
            cv2.rectangle(img, (r[0], r[1]), (r[2], r[3]), bg, -1)
        cv2.putText(img, text, (r[0] + 1, r[3] - 2), FONT, scale, color, 1, cv2.LINE_AA)
        taken.append(r)
        return True

    big = max(0.35, px_per_m / 80.0)
    for room in house.rooms:
        cx, cy = cv.px((room.lo[0] + room.hi[0]) / 2, (room.lo[1] + room.hi[1]) / 2)
        put(f"{room.type} {room.id}", cx, cy, big, (20, 20, 20), bg=(255, 255, 255), force=True)
    small = max(0.28, px_per_m / 120.0)
    b = house.boxes
    objs = sorted(house.objects, key=lambda o: -_footprint_area(b, o))
    for o in objs:
        if not o.box_ids or o.category in ("window", "curtain"):
            continue
        ids = np.asarray(o.box_ids)
        lo = b.lo[ids].min(0)
        hi = b.hi[ids].max(0)
        a, c = cv.rect(lo, hi)
        tw, th = _text_size(o.category, small)
        if (c[0] - a[0]) < tw * 0.6 and (c[1] - a[1]) < th:
            if o.support_id >= 0:
                continue
        put(o.category, (a[0] + c[0]) // 2, (a[1] + c[1]) // 2, small, (10, 10, 10), bg=(255, 255, 240))


def _footprint_area(b, o) -> float:
    if not o.box_ids:
        return 0.0
    ids = np.asarray(o.box_ids)
    ext = b.hi[ids].max(0) - b.lo[ids].min(0)
    return float(ext[0] * ext[1])


def write_png(path: str | os.PathLike, rgb: np.ndarray) -> None:
    """Write an RGB uint8 image as PNG atomically (temp file in the same folder + os.replace)."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    ok, buf = cv2.imencode(".png", cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR))
    if not ok:
        raise ValueError(f"{path}: PNG encoding failed")
    fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".png", dir=folder)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(buf.tobytes())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_topdown(house: House, path: str | os.PathLike, nav: NavGrid | None = None,
                  px_per_m: float = 40.0) -> np.ndarray:
    """Render the top-down map and write it to ``path`` (PNG); returns the image."""
    img = render_topdown(house, nav, px_per_m)
    write_png(path, img)
    return img


def draw_path(img: np.ndarray, house: House, xy, px_per_m: float = 40.0,
              color=(30, 60, 220), goals=()) -> np.ndarray:
    """Draw a walked path (world xy [N, 2]) and goal points onto a :func:`render_topdown`
    image of ``house`` made at the same ``px_per_m`` (in place; returned)."""
    lo, hi = house.bounds
    cv = _Canvas(lo[:2], hi[:2], px_per_m)
    pts = np.array([cv.px(x, y) for x, y in np.asarray(xy, np.float64).reshape(-1, 2)], np.int32)
    if len(pts) > 1:
        cv2.polylines(img, [pts.reshape(-1, 1, 2)], False, color, 2, cv2.LINE_AA)
    if len(pts):
        cv2.circle(img, tuple(int(v) for v in pts[-1]), max(3, int(0.15 * px_per_m)), color, -1)
    for gx, gy in np.asarray(goals, np.float64).reshape(-1, 2):
        cv2.drawMarker(img, cv.px(gx, gy), (20, 160, 40), cv2.MARKER_STAR, 14, 2)
    return img


def draw_points(img: np.ndarray, house: House, xy, px_per_m: float = 40.0,
                color=(40, 90, 220), radius_px: int = 2) -> np.ndarray:
    """Draw points (world xy [N, 2], e.g. goal view points) as small dots onto a top-down
    image of ``house`` made at the same ``px_per_m`` (in place; returned)."""
    lo, hi = house.bounds
    cv = _Canvas(lo[:2], hi[:2], px_per_m)
    for x, y in np.asarray(xy, np.float64).reshape(-1, 2):
        cv2.circle(img, cv.px(x, y), radius_px, color, -1)
    return img
