"""ACEParams: the per-slot device form of ``acejax.config.ACEConfig``.

Every hyperparameter and ablation switch of the decision core is an array leaf, so one compiled
program serves every configuration: a sweep or an ablation table is one batch whose slots carry
different values. A single slot has leaves of shape [] (``suppressible``: [P]); a batch built by
``ACEParams.from_configs`` has a leading axis B on every leaf.

Bin sizes come out in metres and degrees: a position bin is ``pos_bin_voxels`` voxels of
``MapConfig.voxel_m`` (5 × 0.1 m = 0.5 m by default, paper §V-A).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

import jax
import numpy as np

from acejax.config import PLACE_TYPES, ACEConfig, ConfigError, MapConfig
from acejax.memory.frontier_keys import MAX_DIR_BINS
from acejax.memory.history import MAX_WINDOW

# Per-slot codes of ``ACEConfig.baseline``.
BASELINE_ACE = 0
BASELINE_HOLISTIC = 1  # Baseline-1: the VLM picks among evidence and frontiers in one context
BASELINE_SEPARATED = 2  # Baseline-2: sufficiency check, then frontiers by r alone
BASELINE_CODES = {"ace": BASELINE_ACE, "holistic": BASELINE_HOLISTIC,
                  "separated": BASELINE_SEPARATED}


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class ACEParams:
    """Hyperparameters and switches of one slot (leaves []) or of a batch (leaves [B]).

    Decision core (this package): alpha, gamma (Eq. 20); n_z, psi_cov, psi_task, delta, rho_min,
    suppressible (Eq. 23-24); pos_bin_m, dir_bin_deg, dir_bins, status_lifetime (Eq. 15-16);
    w_prog, beta, window, radius_m, prog_activation_m (Eq. 26-30); ahs, vfr, hlp, baseline.
    Carried for the other stages, which read them per slot: coverage_range_m (mapping, Eq. 21),
    dp, dp_verify, bbox (evidence probing).
    """

    alpha: jax.Array  # f32, Eq. 20
    gamma: jax.Array  # f32, Eq. 20
    n_z: jax.Array  # i32, Eq. 24 stale-count threshold N_z
    psi_cov: jax.Array  # f32, Eq. 24 coverage threshold
    psi_task: jax.Array  # f32, Eq. 24 effective task-cue threshold
    delta: jax.Array  # f32, Eq. 23 decay per stale count
    rho_min: jax.Array  # f32, Eq. 23 floor of the retained cue fraction
    suppressible: jax.Array  # bool [P] over PLACE_TYPES, Eq. 24 P_sup
    coverage_range_m: jax.Array  # f32, Eq. 21 ray range (m)
    pos_bin_m: jax.Array  # f32, Eq. 15 position bin side (m)
    dir_bin_deg: jax.Array  # f32, Eq. 15 direction bin width (deg)
    dir_bins: jax.Array  # i32, number of direction bins, ceil(360 / dir_bin_deg)
    status_lifetime: jax.Array  # i32, R_t entries unseen for longer than this many steps go
    w_prog: jax.Array  # f32, Eq. 26
    beta: jax.Array  # f32, Eq. 29 desired minimum progress ratio
    window: jax.Array  # i32, |W| of Eq. 28 (<= MAX_WINDOW)
    radius_m: jax.Array  # f32, R of Eq. 27 (m)
    prog_activation_m: jax.Array  # f32, frontier-driven path (m) beyond which Eq. 30 applies
    dp: jax.Array  # bool
    dp_verify: jax.Array  # bool
    ahs: jax.Array  # bool, h in Eq. 20
    vfr: jax.Array  # bool, rejection Eq. 24
    hlp: jax.Array  # bool, penalty Eq. 26-30
    bbox: jax.Array  # bool
    baseline: jax.Array  # i32, BASELINE_ACE | BASELINE_HOLISTIC | BASELINE_SEPARATED

    @staticmethod
    def from_configs(configs: Sequence[ACEConfig],
                     map_config: MapConfig | None = None) -> "ACEParams":
        """Stack ``configs`` into a batch: every leaf gets a leading axis B = len(configs)."""
        if len(configs) == 0:
            raise ConfigError("configs=[]: need at least one ACEConfig")
        rows = [_row(c, map_config or MapConfig(), i) for i, c in enumerate(configs)]
        out = {}
        for f in fields(ACEParams):
            out[f.name] = jax.device_put(np.stack([r[f.name] for r in rows]))
        return ACEParams(**out)

    @staticmethod
    def from_config(config: ACEConfig, map_config: MapConfig | None = None) -> "ACEParams":
        """One slot (leaves of shape [], ``suppressible`` [P])."""
        return ACEParams.from_configs([config], map_config).slot(0)

    def slot(self, i: int) -> "ACEParams":
        """Slot ``i`` of a batch."""
        return jax.tree_util.tree_map(lambda x: x[i], self)

    @property
    def batch_size(self) -> int:
        return int(self.alpha.shape[0]) if self.alpha.ndim else 1


def _row(c: ACEConfig, m: MapConfig, i: int) -> dict:
    where = f"configs[{i}]"
    if not isinstance(c, ACEConfig):
        raise ConfigError(f"{where}={c!r}: expected an ACEConfig")
    if c.window > MAX_WINDOW:
        raise ConfigError(f"{where}.window={c.window}: at most MAX_WINDOW={MAX_WINDOW} decisions "
                          "(the fixed capacity of the history ring buffer)")
    dir_bins = math.ceil(360.0 / c.dir_bin_deg - 1e-9)
    if dir_bins > MAX_DIR_BINS:
        raise ConfigError(f"{where}.dir_bin_deg={c.dir_bin_deg}: gives {dir_bins} direction bins; "
                          f"the key code holds at most {MAX_DIR_BINS}")
    sup = np.array([p in c.suppressible for p in PLACE_TYPES], dtype=bool)
    f32, i32 = np.float32, np.int32
    return dict(
        alpha=f32(c.alpha), gamma=f32(c.gamma), n_z=i32(c.n_z), psi_cov=f32(c.psi_cov),
        psi_task=f32(c.psi_task), delta=f32(c.delta), rho_min=f32(c.rho_min), suppressible=sup,
        coverage_range_m=f32(c.coverage_range_m), pos_bin_m=f32(c.pos_bin_voxels * m.voxel_m),
        dir_bin_deg=f32(c.dir_bin_deg), dir_bins=i32(dir_bins),
        status_lifetime=i32(c.status_lifetime), w_prog=f32(c.w_prog), beta=f32(c.beta),
        window=i32(c.window), radius_m=f32(c.radius_m),
        prog_activation_m=f32(c.prog_activation_m), dp=np.bool_(c.dp),
        dp_verify=np.bool_(c.dp_verify), ahs=np.bool_(c.ahs), vfr=np.bool_(c.vfr),
        hlp=np.bool_(c.hlp), bbox=np.bool_(c.bbox), baseline=i32(BASELINE_CODES[c.baseline]),
    )
