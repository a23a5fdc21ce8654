"""Wall time of the whole ``dynid paper`` command. Goal: ≤ 15 s on the 2-core machine.

Each run is a subprocess (``python -m dynid paper ...``, output discarded), from interpreter start
to exit: imports, the filter experiment, the simulations, every identification and the printing.
The CPU time (user + system, the subprocess and its workers) is printed too, with the CPU time
the machine's other processes used meanwhile (from ``/proc/stat``) and the load average: the
machine may be shared, and on a busy machine the wall time says more about the neighbours than
about dynid. Extra arguments go to the command (e.g. ``--jobs 1``, ``--quick``).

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


def machine_cpu() -> float | None:
    """CPU seconds every process of the machine has used since boot (Linux), or None."""
    try:
        with open("/proc/stat", encoding="ascii") as fh:
            fields = fh.readline().split()[1:]
    except OSError:
        return None
    user, nice, system, _idle, _iowait, irq, softirq, steal = (int(v) for v in fields[:8])
    return (user + nice + system + irq + softirq + steal) / os.sysconf("SC_CLK_TCK")


def timed(argv: list[str]) -> tuple[float, float, float | None]:
    """Wall and CPU time [s] of a subprocess (user + system, its children included), and the CPU
    time other processes of the machine used meanwhile [s] (None where unknown)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    machine0 = machine_cpu()
    t0 = time.perf_counter()
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    machine1 = machine_cpu()
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    others = None if machine0 is None or machine1 is None else max(machine1 - machine0 - cpu, 0.0)
    return wall, cpu, others


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("extra", nargs="*", help="arguments of dynid paper (after --)")
    args = parser.parse_args()
    argv = [sys.executable, "-m", "dynid", "paper", *args.extra]
    load0 = os.getloadavg()[0]
    walls, cpus = [], []
    for _ in range(args.repeat):
        wall, cpu, others = timed(argv)
        walls.append(wall)
        cpus.append(cpu)
        busy = "" if others is None else f", other processes {others:5.1f} s CPU meanwhile"
        print(f"  run: {wall:6.1f} s wall, {cpu:6.1f} s CPU{busy}", flush=True)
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
