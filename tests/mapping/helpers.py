"""Jitted single-slot kernels shared by the mapping tests (compiled once per grid shape)."""

import jax
import numpy as np

from acejax.mapping import reference as ref
from acejax.mapping.coverage import coverage
from acejax.mapping.frontiers import frontiers
from acejax.mapping.state import DepthViews, MapState
from acejax.mapping.tsdf import derive_island, integrate

integrate_j = jax.jit(integrate)
coverage_j = jax.jit(coverage)
frontiers_j = jax.jit(frontiers)
derive_island_j = jax.jit(derive_island)


def views(obs) -> DepthViews:
    return DepthViews(*(np.asarray(a) for a in obs))


def iou(a, b) -> float:
    a, b = np.asarray(a, bool), np.asarray(b, bool)
    union = np.sum(a | b)
    return 1.0 if union == 0 else float(np.sum(a & b)) / float(union)


def step_both(m: MapState, r: ref.RefMap, pose, obs):
    """One mapping step (integrate, coverage) in JAX and in the reference."""
    m = coverage_j(integrate_j(m, views(obs)), views(obs))
    r = ref.coverage(ref.integrate(r, *obs), *obs)
    return m, r


def frontier_sets(fr, k_max=None):
    """Frontier cell sets of a single-slot Frontiers, in order."""
    label = np.asarray(fr.cell_label)
    n = int(fr.count) if k_max is None else k_max
    return [set(map(tuple, np.argwhere(label == k).tolist())) for k in range(n)]
