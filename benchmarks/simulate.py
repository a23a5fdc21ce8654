"""Real-time factor of ``dynid.simulate.simulate``: arm4 and UR5 at 1 kHz with RK4 (issue 3, §4).

Real-time factor = simulated time / wall-clock time of one ``simulate`` call (set-point
evaluation, gains, rest pose, the RK4 loop with 4 ABA calls per sample, and the 16-bit + noise
measurement). Goals: arm4 ≥ 40× (20 s of motion in ≤ 0.5 s), UR5 ≥ 20×. For scale, the same
closed loop written as a textbook RK4 loop (separate numpy operations for q and q̇ in every stage)
is timed as the baseline. Best and median of several runs (the machine may be shared); the CPU
time of the process is printed too (it depends less on the load of a shared machine, but counts
every BLAS thread, so it can exceed the wall time).

Run: ``PYTHONPATH=src python benchmarks/simulate.py [--repeat 5] [--duration 20]``
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import pinocchio as pin

from dynid import load_robot
from dynid.simulate import default_gains, default_setpoint, simulate

GOALS = {"arm4": 40.0, "ur5": 20.0}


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--duration", type=float, default=20.0)
    args = parser.parse_args()
    print(f"{'robot':6} {'excitation':10} {'best [s]':>9} {'median [s]':>10} {'RTF best':>9} "
          f"{'RTF median':>10} {'RTF CPU':>8} {'goal':>5} {'best/goal':>9} "
          f"{'vs textbook':>11}")  # fmt: skip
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
            kp, kd = default_gains(robot, sp.position([0.0])[0])
            base = []
            for _ in range(max(1, args.repeat // 2)):
                t0 = time.perf_counter()
                ref = textbook_rk4(robot, sp, args.duration, kp, kd, log.q_true[0])
                base.append(time.perf_counter() - t0)
            # Same numbers from both loops (to rounding): the comparison is fair.
            assert np.abs(ref - log.q_true).max() < 1e-9
            best, med = min(times), statistics.median(times)
            rtf, rtf_med = args.duration / best, args.duration / med
            goal = GOALS[name]
            rtf_cpu = args.duration / min(cpu)
            print(f"{name:6} {excitation:10} {best:9.3f} {med:10.3f} {rtf:9.1f} {rtf_med:10.1f} "
                  f"{rtf_cpu:8.1f} {goal:5.0f} {rtf / goal:9.2f} "
                  f"{min(base) / best:10.2f}x")  # fmt: skip


if __name__ == "__main__":
    main()
