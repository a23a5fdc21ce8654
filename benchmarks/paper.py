"""Wall time of the whole ``dynid paper`` command. Goal: ≤ 15 s on the 2-core machine.

Each run is a subprocess (``python -m dynid paper ...``, output discarded), from interpreter start
to exit: imports, the filter experiment, the simulations, every identification and the printing.
The CPU time (user + system, the subprocess and its workers) is printed too, and the load average
before and after: the machine may be shared, and on a busy machine the wall time says more about
the neighbours than about dynid. Extra arguments go to the command (e.g. ``--jobs 2``,
``--quick``).

Run: ``PYTHONPATH=src python benchmarks/paper.py [--repeat 3] [-- --jobs 2]``
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time

GOAL = 15.0  # [s], the whole command


def timed(argv: list[str]) -> tuple[float, float]:
    """Wall and CPU time (user + system of the process and its children) [s] of a subprocess."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("extra", nargs="*", help="arguments of dynid paper (after --)")
    args = parser.parse_args()
    argv = [sys.executable, "-m", "dynid", "paper", *args.extra]
    load0 = os.getloadavg()[0]
    walls, cpus = [], []
    for _ in range(args.repeat):
        wall, cpu = timed(argv)
        walls.append(wall)
        cpus.append(cpu)
        print(f"  run: {wall:6.1f} s wall, {cpu:6.1f} s CPU", flush=True)
    load1 = os.getloadavg()[0]
    best, med = min(walls), statistics.median(walls)
    label = " ".join(["dynid paper", *args.extra])
    heads = f"{'best [s]':>9} {'median [s]':>10} {'CPU [s]':>8} {'goal':>5} {'best/goal':>9}"
    print(f"{'command':28} {heads}")
    print(
        f"{label:28} {best:9.1f} {med:10.1f} {statistics.median(cpus):8.1f} {GOAL:5.0f} "
        f"{best / GOAL:9.2f}"
    )
    print(f"(load average {load0:.1f} before, {load1:.1f} after, on {os.cpu_count()} CPUs)")


if __name__ == "__main__":
    main()
