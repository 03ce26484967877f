"""The ``acejax`` command line. Each command group lives in the module that owns it, exposing
``add_arguments(parser)`` and ``main(args) -> int``; this file only wires them together and
turns expected failures (bad arguments, files, caches, keys, servers, disks, Ctrl-C) into one
line ``acejax <command>: <what> (<file or value>)`` and exit status 2. Anything else is a bug
and keeps its traceback."""

from __future__ import annotations

import argparse
import errno
import importlib
import logging
import sys

# group name -> module; a module with SUBCOMMANDS registers its own sub-parsers.
COMMANDS: dict[str, str] = {
    "run": "acejax.run.commands",
    "sweep": "acejax.run.sweep_commands",
    "ablate": "acejax.eval.ablation_commands",
    "analyze": "acejax.eval.analysis_commands",
    "world": "acejax.world.commands",
    "list": "acejax.run.listing",
    "calibrate": "acejax.perception.calibration_commands",
}
# `acejax bench NAME`: benchmark scripts that print a table and write OUT/bench_NAME.json.
BENCHES: dict[str, str] = {
    "mapping": "acejax.mapping.bench",
    "render": "acejax.render.bench",
    "run": "acejax.run.bench",
}
EXIT_USAGE = 2
# Disk errors worth one line (the run resumes once there is room or permission).
_DISK_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM)


class _Parser(argparse.ArgumentParser):
    """argparse with its usage errors on one line (exit 2, as argparse)."""

    def error(self, message: str):
        self.exit(EXIT_USAGE, f"{self.prog}: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    from acejax import __version__
    parser = _Parser(prog="acejax", description=__doc__)
    parser.add_argument("--version", action="version", version=f"acejax {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(module_name)
        p = sub.add_parser(name, help=(module.__doc__ or "").strip().splitlines()[0])
        module.add_arguments(p)
        p.set_defaults(_main=module.main)
    bench = sub.add_parser("bench", help="benchmarks: print a table, write OUT/bench_NAME.json")
    bench_sub = bench.add_subparsers(dest="bench", required=True, parser_class=_Parser)
    for name, module_name in BENCHES.items():
        module = importlib.import_module(module_name)
        p = bench_sub.add_parser(name, help=(module.__doc__ or "").strip().splitlines()[0])
        module.add_arguments(p)
        p.set_defaults(_main=module.main)
    return parser


def expected_errors() -> tuple[type[BaseException], ...]:
    """Exception types that are bad input or a broken environment, never a bug."""
    from acejax.config import ConfigError
    from acejax.eval.ablation import AblationError
    from acejax.eval.analysis import AnalysisError
    from acejax.perception.errors import BackendFatalError, PerceptionConfigError
    from acejax.render.types import SceneError
    from acejax.run.bank import SceneKeyError
    from acejax.run.records import RecordFileError
    from acejax.run.sharding import ShardingError
    from acejax.tasks.loaders import EpisodeFileError
    from acejax.tasks.suites import SuiteError
    from acejax.world.mesh import SceneFileError
    return (ConfigError, PerceptionConfigError, BackendFatalError, RecordFileError,
            AblationError, AnalysisError, EpisodeFileError, SceneFileError, SuiteError,
            SceneKeyError, ShardingError, SceneError)


def _resume_hint(argv: list[str]) -> str:
    if "--resume" in argv:
        return "run the same command again to resume"
    return "resume with: acejax " + " ".join(argv + ["--resume"])


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    name = "acejax " + args.command + (f" {args.bench}" if args.command == "bench" else "")
    resumable = args.command in ("run", "sweep", "ablate")
    # Warnings through a root handler, which the progress bar redirects above itself.
    logging.basicConfig(level=logging.WARNING, format="%(name)s: %(message)s")
    from acejax import compile_cache
    compile_cache.enable()

    def say(text: str) -> int:
        sys.stderr.write(f"{name}: {text}\n")
        return EXIT_USAGE

    from acejax.perception.errors import VLMUnavailableError
    try:
        return int(args._main(args) or 0)
    except KeyboardInterrupt:
        return say("interrupted" + (f"; {_resume_hint(argv)}" if resumable else ""))
    except SystemExit as e:
        if isinstance(e.code, str):  # a command's own one-line refusal
            text = e.code
            return say(text[len(name) + 2:] if text.startswith(name + ": ") else text)
        raise
    except VLMUnavailableError as e:
        return say(f"{e}; {_resume_hint(argv)}" if resumable else str(e))
    except expected_errors() as e:
        return say(str(e))
    except OSError as e:
        if e.errno not in _DISK_ERRNOS:
            raise
        where = f" ({e.filename})" if e.filename else ""
        return say(f"cannot write: {e.strerror}{where}"
                   + (f"; {_resume_hint(argv)} once fixed" if resumable else ""))


if __name__ == "__main__":
    sys.exit(main())
