"""Settings of the whole test session.

The suite runs as two xdist workers (``-n 2`` in pyproject: CI has two cores, and much of a
test's time is single-threaded tracing and compiling), one test file at a time (``--dist
loadfile``): a file's module fixtures (several are whole runs) are then built once, not once per
worker that got some of its tests, and its tests reuse the programs its earlier tests traced.
Files start in collection order (``--no-loadscope-reorder``), which
:func:`pytest_collection_modifyitems` makes long files first (``LONG_FIRST``), so that no long
file starts last and leaves one worker idle.

The workers, and the ``acejax`` subprocesses that tests start, compile many of the same small
programs (the demo suite at B = 3, 64² views) and build the same suites. So the session gives
them one XLA compilation cache and one suite cache: the first process to compile a program or
build a suite stores it and the others load it. Both folders are new for each session and
removed after it, so no test depends on what an earlier session left, and tests never write
into the user's ``~/.cache/acejax``. A folder set in the environment (``ACEJAX_COMPILE_CACHE``,
``ACEJAX_SUITE_CACHE``) is used as it is.
"""

import os
import shutil
import tempfile
from pathlib import Path

from acejax import compile_cache
from acejax.tasks import suite_cache

# The longest files first (seconds of one worker with fresh caches, from `--durations`): most
# are end-to-end runs. The demo golden run (test_driver) compiles the programs that
# test_commands_e2e, test_controls, test_distributed, test_cli_errors, test_bench_run and
# test_device use (the same suite and shapes), so the long ones of those start after the files
# with programs of their own. Every other file follows in its usual order.
LONG_FIRST = (
    "run/test_driver.py",                 # the demo's golden records, kill and resume: ~250 s
    "run/test_sharding.py",               # the 2-device checks (a process of its own): ~90 s
    "perception/test_calibration.py",     # ~60 s
    "eval/test_commands_e2e.py",          # sweep, ablate and VLM-set runs: ~90 s once warm
    "tasks/test_suite_files.py",
    "perception/test_simulated_backend.py",
    "perception/test_simulated_grounding.py",
    "run/test_controls.py",
    "run/test_distributed.py",
    "run/test_cli_errors.py",
)

_TESTS = Path(__file__).resolve().parent

_OWNED = []  # folders this process made for the session (the controller's, or a lone run's)


def pytest_configure(config):
    # The controller runs this before it starts the workers, which inherit its environment.
    for env, prefix in ((compile_cache.ENV, "acejax-test-xla-"),
                        (suite_cache.ENV, "acejax-test-suites-")):
        if env not in os.environ:
            os.environ[env] = tempfile.mkdtemp(prefix=prefix)
            _OWNED.append(os.environ[env])
    compile_cache.enable()


def pytest_unconfigure(config):
    for path in _OWNED:
        shutil.rmtree(path, ignore_errors=True)


def pytest_collection_modifyitems(session, config, items):
    rank = {name: k for k, name in enumerate(LONG_FIRST)}

    def key(item):
        try:
            return rank.get(Path(item.path).resolve().relative_to(_TESTS).as_posix(), len(rank))
        except ValueError:  # a test outside this folder
            return len(rank)

    items.sort(key=key)  # stable: the order within a file, and of the other files, is kept
