"""Named configurations: the rows of the paper's ablation tables (Tables 4-6) as ACEConfigs.

Baselines switch off what they do not have (§V-E): Baseline-1 decides holistically, Baseline-2
checks sufficiency then follows r alone; the progressive rows add DP (or DP without
verification), AHS, VFR and HLP one at a time; the leave-one-out rows remove one from full ACE.
For goal-oriented suites DP is EVPLV (evidential visual points with verification).
"""

from __future__ import annotations

from acejax.config import ACEConfig, ConfigError

_OFF = dict(dp=False, ahs=False, vfr=False, hlp=False)

METHODS: dict[str, ACEConfig] = {
    "baseline-1": ACEConfig(baseline="holistic", **_OFF),
    "baseline-2": ACEConfig(baseline="separated", **_OFF),
    "dp-no-verify": ACEConfig(dp=True, dp_verify=False, ahs=False, vfr=False, hlp=False),
    "dp": ACEConfig(dp=True, ahs=False, vfr=False, hlp=False),
    "dp+ahs": ACEConfig(dp=True, ahs=True, vfr=False, hlp=False),
    "dp+ahs+vfr": ACEConfig(dp=True, ahs=True, vfr=True, hlp=False),
    "ace": ACEConfig(),
    "no-dp": ACEConfig(dp=False),
    "no-ahs": ACEConfig(ahs=False),
    "no-vfr": ACEConfig(vfr=False),
    "no-hlp": ACEConfig(hlp=False),
    "ace-bbox": ACEConfig(bbox=True),
}


def method(name: str) -> ACEConfig:
    try:
        return METHODS[name]
    except KeyError:
        raise ConfigError(f"unknown method {name!r}; known: {', '.join(METHODS)}") from None
