"""Synthetic box scenes for the render tests (hand-built, independent of acejax.world)."""

from __future__ import annotations

import math

import numpy as np

from acejax.world.types import BoxSet

WALL_H = 2.6


def two_rooms() -> BoxSet:
    """Rooms A = [0, 4]×[0, 3] and B = [4, 7]×[0, 3] (interiors up to half-wall insets), walls
    0.1 m thick with a doorway y ∈ [1.0, 1.9] (z < 2.1) in the partition x = 4, per-room floors
    and ceilings, and furniture: a table with four legs and a cup on it, a cabinet, a bed with
    a pillow, and a picture on B's east wall. Instance ids: see ``INSTANCES``."""
    boxes = []  # (lo, hi, instance, rgb)

    def add(lo, hi, inst, rgb):
        boxes.append((lo, hi, inst, rgb))

    t, h = 0.05, WALL_H
    add((0, 0, -0.05), (4, 3, 0), 0, (150, 110, 70))  # floor A
    add((4, 0, -0.05), (7, 3, 0), 1, (120, 120, 130))  # floor B
    add((0, 0, h), (4, 3, h + 0.05), 2, (235, 235, 230))  # ceiling A
    add((4, 0, h), (7, 3, h + 0.05), 3, (230, 230, 240))  # ceiling B
    wall = (200, 195, 185)
    add((-t, -t, 0), (7 + t, t, h), 4, wall)  # south
    add((-t, 3 - t, 0), (7 + t, 3 + t, h), 4, wall)  # north
    add((-t, -t, 0), (t, 3 + t, h), 4, wall)  # west
    add((7 - t, -t, 0), (7 + t, 3 + t, h), 4, wall)  # east
    add((4 - t, t, 0), (4 + t, 1.0, h), 4, wall)  # partition, south of the door
    add((4 - t, 1.9, 0), (4 + t, 3 - t, h), 4, wall)  # partition, north of the door
    add((4 - t, 1.0, 2.1), (4 + t, 1.9, h), 4, wall)  # lintel
    table = (90, 60, 30)
    add((1.0, 1.0, 0.72), (2.0, 1.8, 0.76), 5, table)  # table top
    for x in (1.02, 1.93):
        for y in (1.02, 1.73):
            add((x, y, 0), (x + 0.05, y + 0.05, 0.72), 5, table)  # legs
    add((1.4, 1.3, 0.76), (1.5, 1.4, 0.86), 6, (200, 30, 30))  # cup on the table
    add((t, 2.0, 0), (0.5, 2.9, 1.8), 7, (60, 90, 160))  # cabinet against the west wall
    add((5.0, t, 0), (6.9, 1.5, 0.5), 8, (180, 170, 220))  # bed
    add((6.3, 0.3, 0.5), (6.8, 1.2, 0.62), 9, (250, 250, 250))  # pillow on the bed
    add((7 - t - 0.02, 1.5, 1.2), (7 - t, 2.2, 1.7), 10, (30, 160, 60))  # picture
    lo = np.array([b[0] for b in boxes], np.float32)
    hi = np.array([b[1] for b in boxes], np.float32)
    return BoxSet(lo=lo, hi=hi, instance=np.array([b[2] for b in boxes], np.int32),
                  rgb=np.array([b[3] for b in boxes], np.uint8))


INSTANCES = {"floor A": 0, "floor B": 1, "ceiling A": 2, "ceiling B": 3, "wall": 4, "table": 5,
             "cup": 6, "cabinet": 7, "bed": 8, "pillow": 9, "picture": 10}

# Agent poses (x, y, yaw) inside the two rooms, looking at furniture, walls and the doorway.
POSES = np.array([
    [2.6, 0.6, math.radians(120)],  # A: table, cup, cabinet
    [3.0, 1.4, 0.0],  # A: through the doorway into B
    [5.5, 2.4, math.radians(-60)],  # B: bed, pillow, picture
    [6.2, 2.6, math.radians(200)],  # B: back through the doorway
], np.float32)


def shifted(boxes: BoxSet, offset) -> BoxSet:
    """The same boxes translated by ``offset`` [3]."""
    off = np.asarray(offset, np.float32)
    return BoxSet(lo=boxes.lo + off, hi=boxes.hi + off, instance=boxes.instance, rgb=boxes.rgb)
