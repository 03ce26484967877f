import jax
import numpy as np
import pytest

from acejax.config import PLACE_TYPES, ACEConfig, ConfigError
from acejax.policy.params import (BASELINE_ACE, BASELINE_SEPARATED, ACEParams)


def test_from_configs_stacks_every_leaf_per_slot():
    cfgs = [ACEConfig(), ACEConfig(alpha=0.5, gamma=1.0, vfr=False, baseline="separated",
                                   suppressible=("bathroom",), window=8)]
    p = ACEParams.from_configs(cfgs)
    for leaf in jax.tree_util.tree_leaves(p):
        assert leaf.shape[0] == 2
    assert p.suppressible.shape == (2, len(PLACE_TYPES))
    np.testing.assert_allclose(p.alpha, [1.6, 0.5])
    np.testing.assert_array_equal(p.vfr, [True, False])
    np.testing.assert_array_equal(p.baseline, [BASELINE_ACE, BASELINE_SEPARATED])
    np.testing.assert_array_equal(p.window, [4, 8])
    assert p.suppressible[1].sum() == 1 and p.suppressible[1][PLACE_TYPES.index("bathroom")]
    assert not p.suppressible[0][PLACE_TYPES.index("hallway")]
    assert p.batch_size == 2


def test_paper_defaults():
    p = ACEParams.from_config(ACEConfig())
    assert p.alpha.shape == () and p.suppressible.shape == (len(PLACE_TYPES),)
    vals = {k: float(getattr(p, k)) for k in ("alpha", "gamma", "psi_cov", "psi_task", "delta",
                                              "rho_min", "w_prog", "beta", "radius_m",
                                              "prog_activation_m", "pos_bin_m", "dir_bin_deg")}
    assert vals == pytest.approx(dict(alpha=1.6, gamma=2.0, psi_cov=0.35, psi_task=0.35,
                                      delta=0.35, rho_min=0.10, w_prog=0.30, beta=0.35,
                                      radius_m=8.0, prog_activation_m=10.0, pos_bin_m=0.5,
                                      dir_bin_deg=30.0))
    assert int(p.n_z) == 1 and int(p.window) == 4 and int(p.status_lifetime) == 20


@pytest.mark.parametrize("cfgs, field", [
    ([ACEConfig(window=17)], "window"),
    ([ACEConfig(dir_bin_deg=2.0)], "dir_bin_deg"),
    ([ACEConfig(), "not a config"], "configs[1]"),
    ([], "configs"),
])
def test_bad_configs_name_the_field(cfgs, field):
    with pytest.raises(ConfigError, match=field.replace("[", r"\[")):
        ACEParams.from_configs(cfgs)
