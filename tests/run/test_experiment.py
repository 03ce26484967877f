"""Experiment files: loading, validation and CLI precedence; the shipped files all load."""

import argparse
from pathlib import Path

import pytest

from acejax.eval import ablation_commands
from acejax.run import sweep_commands
from acejax.run.experiment import ExperimentError, load_experiment, resolve

EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"


def _args(module, argv):
    p = argparse.ArgumentParser()
    module.add_arguments(p)
    return p.parse_args(argv)


def test_cli_overrides_file_overrides_defaults(tmp_path):
    f = tmp_path / "e.toml"
    f.write_text('command = "sweep"\nsuite = "demo"\nbudget = 7\nbatch = 4\n[grid]\nalpha = [1, 2]\n')
    s = resolve(_args(sweep_commands, ["--experiment", str(f), "--batch", "2"]), "sweep",
                sweep_commands.SWEEP_DEFAULTS)
    assert (s["suite"], s["budget"], s["batch"], s["resolution"]) == ("demo", 7, 2, 128)
    assert s["grid"] == {"alpha": [1, 2]} and sweep_commands._grid_specs(s["grid"]) == ["alpha=1,2"]


@pytest.mark.parametrize("text, match", [
    ('command = "ablate"\nsuite = "demo"\n', "this is `acejax sweep`"),
    ('suite = "demo"\nbugdet = 3\n', "unknown setting 'bugdet'"),
    ('suite = "demo"\nbatch = 0\n', "batch=0"),
    ('suite = "demo"\ndevices = 0\n', "devices=0"),
    ('suite = "demo"\nbatch = 3\ndevices = 2\n', "batch=3: must be a multiple of devices=2"),
    ("suite = [", "not valid TOML"),
    ("budget = 3\n", "--suite"),
])
def test_bad_files_name_the_problem(tmp_path, text, match):
    f = tmp_path / "e.toml"
    f.write_text(text)
    with pytest.raises(ExperimentError, match=match):
        resolve(_args(sweep_commands, ["--experiment", str(f)]), "sweep",
                sweep_commands.SWEEP_DEFAULTS)


def test_missing_file_is_named(tmp_path):
    with pytest.raises(ExperimentError, match="nope.toml: cannot read"):
        load_experiment(tmp_path / "nope.toml", "sweep")


def test_shipped_experiments_resolve():
    files = sorted(EXPERIMENTS.glob("*.toml"))
    assert len(files) >= 7
    for f in files:
        module, defaults = ((sweep_commands, sweep_commands.SWEEP_DEFAULTS)
                            if f.stem.startswith("sweep") else
                            (ablation_commands, ablation_commands.ABLATE_DEFAULTS))
        cmd = "sweep" if module is sweep_commands else "ablate"
        s = resolve(_args(module, ["--experiment", str(f)]), cmd, defaults)
        assert s["suite"]


def test_run_settings_take_the_suites_budgets_unless_overridden():
    from types import SimpleNamespace
    from acejax.run.experiment import run_settings
    suite = SimpleNamespace(spec=SimpleNamespace(budget_eqa=20, budget_goal=30))
    base = {"batch": 4, "checkpoint_every": 5, "progress": False, "budget": None}
    rs = run_settings(base, suite)
    assert (rs.batch, rs.budget_eqa, rs.budget_goal, rs.checkpoint_every) == (4, 20, 30, 5)
    assert rs.devices is None
    rs = run_settings({**base, "budget": 7, "devices": 2}, suite)
    assert (rs.budget_eqa, rs.budget_goal, rs.devices) == (7, 7, 2)
