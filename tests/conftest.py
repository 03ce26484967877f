"""Settings of the whole test session.

The suite runs as two xdist workers (``-n 2`` in pyproject: CI has two cores, and much of a test's
time is single-threaded tracing and compiling). The workers, and the ``acejax`` subprocesses
that tests start, compile many of the same small programs (the demo suite at B = 2-3, 64² views)
and build the same suites. So the session gives them one XLA compilation cache and one suite
cache: the first process to compile a program or build a suite stores it and the others load
it. Both folders are new for each session and removed after it, so no test depends on what an
earlier session left, and tests never write into the user's ``~/.cache/acejax``. A folder set in
the environment (``ACEJAX_COMPILE_CACHE``, ``ACEJAX_SUITE_CACHE``) is used as it is.
"""

import os
import shutil
import tempfile

from acejax import compile_cache
from acejax.tasks import suite_cache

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
