"""Profile an ``acejax`` command over all of its threads (the VLM queue has its own).

    python experiments/profile_run.py OUT.pstat [--clock cpu|wall] -- bench run --batch 64 ...

Runs the command under yappi (``pip install yappi``; cProfile sees only the main thread),
saves a pstats file and prints the functions of most own time and the per-thread totals.
With ``--clock cpu`` (the default) a thread waiting on the device costs nothing, so the
figures are the host's share of a run; ``wall`` adds the waits.
"""

from __future__ import annotations

import argparse
import pstats
import sys


def main(argv: list[str]) -> int:
    if "--" not in argv:
        raise SystemExit(__doc__)
    cut = argv.index("--")
    p = argparse.ArgumentParser()
    p.add_argument("out")
    p.add_argument("--clock", choices=("cpu", "wall"), default="cpu")
    p.add_argument("--top", type=int, default=40)
    args = p.parse_args(argv[:cut])
    import yappi

    from acejax.cli import main as acejax_main
    yappi.set_clock_type(args.clock)
    yappi.start()
    try:
        rc = acejax_main(argv[cut + 1:])
    finally:
        yappi.stop()
        yappi.get_func_stats().save(args.out, type="pstat")
        yappi.get_thread_stats().print_all()
    stats = pstats.Stats(args.out)
    stats.sort_stats("tottime").print_stats(args.top)
    return rc or 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
