"""Where ``acejax bench NAME`` writes: ``--out DIR`` (``DIR/bench_NAME.json``) or a ``.json``
path; without ``--out``, the project's ``results/`` folder, and only when the command runs
inside the project (a benchmark started elsewhere must not litter the current folder)."""

from __future__ import annotations

import argparse
from pathlib import Path

from acejax.config import ConfigError


def project_root(start: Path | None = None) -> Path | None:
    """The nearest folder at or above ``start`` (default: the current one) whose
    pyproject.toml names the acejax project."""
    here = (start or Path.cwd()).resolve()
    for d in (here, *here.parents):
        p = d / "pyproject.toml"
        if p.is_file() and 'name = "acejax"' in p.read_text(errors="replace"):
            return d
    return None


def bench_path(out: str | None, name: str, start: Path | None = None) -> str:
    if out is None:
        root = project_root(start)
        if root is None:
            raise ConfigError(f"--out is needed outside the acejax project (the default is the "
                              f"project's results/; here: {start or Path.cwd()})")
        return str(root / "results" / f"bench_{name}.json")
    if out.endswith(".json"):
        return out
    return str(Path(out) / f"bench_{name}.json")


def add_output_arguments(parser: argparse.ArgumentParser, name: str) -> None:
    """--device-name, --out and --fresh, as every ``acejax bench NAME`` takes them."""
    parser.add_argument("--device-name", default=None,
                        help="device label for the rows (default: detected)")
    parser.add_argument("--out", default=None,
                        help=f"output folder (OUT/bench_{name}.json) or .json path; default: the "
                             "project's results/ (inside the project only)")
    parser.add_argument("--fresh", action="store_true", help="discard rows already in --out")
