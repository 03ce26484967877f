"""Warp runtime initialisation without the start-up chatter of a CPU-only machine.

Warp 1.20 prints three things on a machine without an NVIDIA driver: a greeting with its
device list, a "module ... load on device 'cpu'" line per kernel module (both Python logging,
silenced by ``warp.config.log_level``), and, from native code while it probes for
``libcuda.so`` (``native/cuda_util.cpp``), "Warp CUDA warning: Could not find or load the
NVIDIA CUDA driver". The native line has no Warp option: it is written straight to file
descriptor 2 by ``wp_init``. :func:`init_warp` therefore captures fd 2 for the duration of
``wp.init()`` only and writes everything it caught back to stderr except that one line, so
no other message (a real initialisation error) is lost, and stderr is never redirected
outside the call.
"""

from __future__ import annotations

import os
import sys
import tempfile

import warp as wp

NO_DRIVER_LINE = b"Could not find or load the NVIDIA CUDA driver"


def init_warp() -> None:
    """Initialise Warp with warnings and errors only, and without the native
    no-CUDA-driver line (see the module docstring)."""
    if hasattr(wp.config, "log_level") and hasattr(wp, "LOG_WARNING"):  # Warp >= 1.20
        wp.config.log_level = max(wp.config.log_level, wp.LOG_WARNING)
    elif hasattr(wp.config, "quiet"):  # older releases the pin allows
        wp.config.quiet = True
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no stderr to keep clean
        wp.init()
        return
    with tempfile.TemporaryFile() as caught:
        os.dup2(caught.fileno(), 2)
        try:
            wp.init()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            caught.seek(0)
            kept = [ln for ln in caught.read().splitlines(keepends=True)
                    if NO_DRIVER_LINE not in ln]
    if kept:
        os.write(2, b"".join(kept))
