"""Real-time factor of ``dynid.simulate`` and of the whole ``dynid simulate`` command.

1. The library (issue 3, §4): arm4 and UR5 at 1 kHz with RK4.
   Real-time factor = simulated time / wall-clock time of one ``simulate`` call (set-point
   evaluation, gains, rest pose, the RK4 loop, and the 16-bit + noise measurement) with the
   default step length (``N`` samples per RK4 step, chosen from the closed loop's stiffest mode;
   N + 3 ABA calls per N samples). Goals: arm4 ≥ 40× (20 s of motion in ≤ 0.5 s), UR5 ≥ 20×.
   For scale, the same closed loop written as a textbook RK4 loop at Δ (separate numpy
   operations for q and q̇ in every stage) is timed as the baseline. One RK4 step per sample
   (``RK4(samples_per_step=1)``, 4 ABA calls per sample: the textbook loop's numbers) is timed
   too, with the default's largest |q| difference from it in 16-bit LSB.
2. The command: ``dynid simulate --urdf arm4 --out LOG.csv --duration 20`` in a subprocess, from
   interpreter start to the written CSV (imports, URDF, set-point, simulation, CSV), against real
   time. Goal ≥ 20× (20 s in ≤ 1 s); ``--samples-per-step 1`` is timed in alternation. The
   phases are timed in this process as well, and the CSV writer against
   ``numpy.savetxt(fmt="%.17g")`` (the same bytes).

Best and median of several runs (the machine may be shared: the load average is printed); the
CPU time is printed too (it depends less on the load of a shared machine, but counts every BLAS
thread, so it can exceed the wall time).

Run: ``PYTHONPATH=src python benchmarks/simulate.py [--repeat 5] [--duration 20] [--only command]``
"""

from __future__ import annotations

import argparse
import io
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from dynid import load_robot
from dynid.simulation.control import default_gains
from dynid.simulation.simulator import RK4, default_setpoint, simulate

GOALS = {"arm4": 40.0, "ur5": 20.0}
COMMAND_GOAL = 20.0  # whole `dynid simulate` command, arm4, 20 s


def textbook_rk4(robot, setpoint, duration, kp, kd, q0, dt=1e-3):
    """Baseline: plain RK4 loop, set-point at every stage time, one numpy op per term."""
    model, data = robot.model, robot.data
    steps = round(duration / dt)
    grid = np.arange(2 * steps + 1) * (dt / 2)
    ref = setpoint.position(grid)
    q, v = q0.copy(), np.zeros(robot.nq)
    out = np.empty((steps + 1, robot.nq))
    h2, h6 = dt / 2, dt / 6
    for i in range(steps):
        out[i] = q
        r1, r2, r3 = ref[2 * i], ref[2 * i + 1], ref[2 * i + 2]
        a1 = pin.aba(model, data, q, v, kp * (r1 - q) - kd * v)
        q2, v2 = q + h2 * v, v + h2 * a1
        a2 = pin.aba(model, data, q2, v2, kp * (r2 - q2) - kd * v2)
        q3, v3 = q + h2 * v2, v + h2 * a2
        a3 = pin.aba(model, data, q3, v3, kp * (r2 - q3) - kd * v3)
        q4, v4 = q + dt * v3, v + dt * a3
        a4 = pin.aba(model, data, q4, v4, kp * (r3 - q4) - kd * v4)
        q = q + h6 * (v + 2 * v2 + 2 * v3 + v4)
        v = v + h6 * (a1 + 2 * a2 + 2 * a3 + a4)
    out[steps] = q
    return out


def library(args: argparse.Namespace) -> None:
    """Part 1: ``simulate`` alone (default step length), against the textbook RK4 loop."""
    print(f"{'robot':6} {'excitation':10} {'N':>2} {'best [s]':>9} {'median [s]':>10} "
          f"{'RTF best':>9} {'RTF median':>10} {'RTF CPU':>8} {'goal':>5} {'best/goal':>9} "
          f"{'vs textbook':>11} {'RTF N=1':>8} {'vs N=1 [LSB]':>12}")  # fmt: skip
    for name in ("arm4", "ur5"):
        robot = load_robot(name)
        for excitation in ("steps", "fourier"):
            sp = default_setpoint(robot, excitation, args.duration)
            times, cpu = [], []
            for _ in range(args.repeat):
                t0, c0 = time.perf_counter(), time.process_time()
                log = simulate(robot, sp, args.duration)
                times.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
            # One RK4 step per sample, and how far the default's
            # positions are from it.
            one = []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                log1 = simulate(robot, sp, args.duration, integrator=RK4(samples_per_step=1))
                one.append(time.perf_counter() - t0)
            lsb = 2 * np.pi / 2**16
            dq_lsb = np.abs(log1.q_true - log.q_true).max() / lsb
            kp, kd = default_gains(robot, sp.position([0.0])[0])
            base = []
            for _ in range(max(1, args.repeat // 2)):
                t0 = time.perf_counter()
                ref = textbook_rk4(robot, sp, args.duration, kp, kd, log.q_true[0])
                base.append(time.perf_counter() - t0)
            # The same numbers from the textbook loop and from one step per sample (to
            # rounding): the baseline computes what the default approximates.
            assert np.abs(ref - log1.q_true).max() < 1e-9
            best, med = min(times), statistics.median(times)
            rtf, rtf_med = args.duration / best, args.duration / med
            goal = GOALS[name]
            rtf_cpu = args.duration / min(cpu)
            span = log.meta["samples_per_step"]
            print(f"{name:6} {excitation:10} {span:2d} {best:9.3f} {med:10.3f} {rtf:9.1f} "
                  f"{rtf_med:10.1f} {rtf_cpu:8.1f} {goal:5.0f} {rtf / goal:9.2f} "
                  f"{min(base) / best:10.2f}x {args.duration / min(one):8.1f} "
                  f"{dq_lsb:12.2g}")  # fmt: skip


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def command(args: argparse.Namespace) -> None:
    """Part 2: the whole ``dynid simulate`` command in a subprocess, and its phases here."""
    from dynid.logs import write_log
    from dynid.logs._columns import PREFIXES

    duration = args.duration
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "a.csv"
        argv = [sys.executable, "-m", "dynid", "simulate", "--urdf", "arm4", "--out", str(out)]
        argv += ["--duration", f"{duration:g}"]
        # As an installed package runs: with its bytecode cached (a warm-up run writes it where
        # PYTHONDONTWRITEBYTECODE had kept Python from doing so).
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, env=env)
        walls, cpus = [], []
        # One RK4 step per sample, timed in alternation.
        spanned = [*argv, "--samples-per-step", "1"]
        walls2 = []
        load = os.getloadavg()[0]
        for _ in range(args.repeat):
            c0, t0 = _children_cpu(), time.perf_counter()
            subprocess.run(argv, check=True, stdout=subprocess.DEVNULL, env=env)
            walls.append(time.perf_counter() - t0)
            cpus.append(_children_cpu() - c0)
            t0 = time.perf_counter()
            subprocess.run(spanned, check=True, stdout=subprocess.DEVNULL, env=env)
            walls2.append(time.perf_counter() - t0)
        # Interpreter start and imports alone: `dynid simulate --help` imports no more than the
        # parser, so time the imports `run` makes directly.
        imports = [
            sys.executable, "-c",
            "import dynid.cli, dynid.logs, dynid.simulation.measurement, dynid.model.robot, "
            "dynid.simulation.setpoints, dynid.simulation.simulator, pinocchio",
        ]  # fmt: skip
        start = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            subprocess.run(imports, check=True, env=env)
            start.append(time.perf_counter() - t0)
        # The phases in this process (imports already done).
        phases: dict[str, list[float]] = {"URDF": [], "set-point": [], "simulate": [], "CSV": []}
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            robot = load_robot("arm4")
            t1 = time.perf_counter()
            sp = default_setpoint(robot, "steps", duration)
            t2 = time.perf_counter()
            log = simulate(robot, sp, duration)
            t3 = time.perf_counter()
            write_log(log, out)
            t4 = time.perf_counter()
            for key, dt in zip(phases, (t1 - t0, t2 - t1, t3 - t2, t4 - t3), strict=True):
                phases[key].append(dt)
        rows = np.hstack(
            [log.t[:, None]] + [getattr(log, f) for f in PREFIXES if getattr(log, f) is not None]
        )
        savetxt = []
        for _ in range(args.repeat):
            buffer = io.StringIO()
            t0 = time.perf_counter()
            np.savetxt(buffer, rows, delimiter=",", fmt="%.17g")
            savetxt.append(time.perf_counter() - t0)
        load = max(load, os.getloadavg()[0])
    best, med = min(walls), statistics.median(walls)
    cpus_here = os.cpu_count()
    print(f"\ndynid simulate --urdf arm4 --duration {duration:g} --out a.csv (subprocess, "
          f"{args.repeat} runs, load average up to {load:.1f} on {cpus_here} CPUs)")  # fmt: skip
    print(f"  wall best {best:.3f} s, median {med:.3f} s; CPU best {min(cpus):.3f} s")
    print(f"  real-time factor: best {duration / best:.1f}x, median {duration / med:.1f}x, "
          f"CPU {duration / min(cpus):.1f}x; goal {COMMAND_GOAL:.0f}x: best/goal "
          f"{duration / best / COMMAND_GOAL:.2f}")  # fmt: skip
    best2, med2 = min(walls2), statistics.median(walls2)
    print(
        f"  with --samples-per-step 1: wall best {best2:.3f} s, median {med2:.3f} s; real-time "
        f"factor best {duration / best2:.1f}x, median {duration / med2:.1f}x"
    )
    print(
        f"  of which: interpreter + imports {min(start):.3f} s, "
        + ", ".join(f"{k} {min(v):.3f} s" for k, v in phases.items())
    )
    print(
        f"  CSV writer {min(phases['CSV']):.3f} s vs numpy.savetxt {min(savetxt):.3f} s "
        f"({rows.size} numbers): {min(savetxt) / min(phases['CSV']):.1f}x faster"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--only", choices=("library", "command"), help="run one part only")
    args = parser.parse_args()
    if args.only != "command":
        library(args)
    if args.only != "library":
        command(args)


if __name__ == "__main__":
    main()
