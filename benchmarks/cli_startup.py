"""Start-up time of the command line: ``dynid --help`` and ``dynid <command> --help``.

Each is run in a subprocess (``python -m dynid ...``), from interpreter start to exit. Goal:
≤ 0.3 s for the command listing (``dynid --help``, which imports no command module).
``dynid <command> --help`` imports that command's module, which imports at its top the library
the command runs: those are timed for information, without a goal. For scale, the bare
interpreter (``python -c pass``, with this environment's ``site`` and ``.pth`` files) is timed as
the floor, and ``python -c "import numpy"`` as what a single heavy import costs. The packages a
``--help`` loads are listed if any of numpy, scipy, Pinocchio, lxml, matplotlib or meshcat is
among them.

Bytecode is cached as for an installed package (a warm-up run writes it, also where
PYTHONDONTWRITEBYTECODE is set). Best and median of several runs; the load average is printed
(the machine may be shared).

Run: ``PYTHONPATH=src python benchmarks/cli_startup.py [--repeat 7]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

from dynid.cli import COMMANDS

GOAL = 0.3  # [s]
HEAVY = ("numpy", "scipy", "pinocchio", "lxml", "matplotlib", "meshcat")


def timed(argv: list[str], env: dict[str, str], repeat: int) -> tuple[float, float]:
    """Best and median wall time [s] of a subprocess."""
    subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, env=env)  # warm-up
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, env=env)
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times)


def heavy_modules(args: list[str], env: dict[str, str]) -> list[str]:
    """The heavy packages that ``dynid ARGS`` has imported when it exits."""
    probe = (
        "import atexit, json, sys\n"
        f"atexit.register(lambda: print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]), "
        "file=sys.stderr))\n"
        "from dynid.cli import main\n"
        f"sys.exit(main({args!r}))"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, env=env, check=False
    )
    return json.loads(out.stderr.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    load = os.getloadavg()[0]
    py = sys.executable
    floor, _ = timed([py, "-c", "pass"], env, args.repeat)
    numpy, _ = timed([py, "-c", "import numpy"], env, args.repeat)
    print(f"python -c pass: {floor:.3f} s (floor); python -c 'import numpy': {numpy:.3f} s")
    print(f"{'command':28} {'best [s]':>9} {'median [s]':>10} {'goal':>5} {'best/goal':>9}  heavy")
    for cmd in ["", *COMMANDS]:
        argv = ([cmd] if cmd else []) + ["--help"]
        best, med = timed([py, "-m", "dynid", *argv], env, args.repeat)
        heavy = heavy_modules(argv, env)
        label = "dynid " + " ".join(argv)
        goal = f"{GOAL:5.1f} {best / GOAL:9.2f}" if not cmd else f"{'-':>5} {'-':>9}"
        print(f"{label:28} {best:9.3f} {med:10.3f} {goal}  {', '.join(heavy) or '-'}")
    load = max(load, os.getloadavg()[0])
    print(f"(load average up to {load:.1f} on {os.cpu_count()} CPUs)")


if __name__ == "__main__":
    main()
