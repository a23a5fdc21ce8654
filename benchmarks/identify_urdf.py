"""End-to-end ``identify_robot`` on a 60 s, 1 kHz UR5 log, and the regressor assembly.

1. End to end: ``identify_robot(perturbed.urdf, [log.npz], out=identified.urdf)`` — reading the
   log, preparing it, the automatic filter choice, the physically consistent estimate, the
   training torque fit and the URDF write. Goal: <= 3 s. The log is the acceptance tests' UR5
   scenario (Fourier set-point, 2^18 counts per turn, torque noise 0.05 N·m), 60 s long.
   Measured twice: as shipped (BLAS limited to one thread inside the engine) and with OpenBLAS's
   default threads, to show what the limit buys on this machine.
2. Regressor assembly: ``dynid.identification.regressor.joint_torque_regressor`` over the samples
the
   identification used (K = ``result.n_samples``) against a bare Python loop calling
   ``pinocchio.computeJointTorqueRegressor`` once per sample (the floor any Python assembly
   pays). Goal: ratio <= 1.5. Interleaved, median of the repeats.

Run: PYTHONPATH=src python benchmarks/identify_urdf.py [--repeats 3]
"""

import argparse
import contextlib
import os
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import threadpoolctl

from dynid import identify_robot, load_robot
from dynid.identification.regressor import joint_torque_regressor
from dynid.identification.samples import filter_logs
from dynid.logs import write_log
from dynid.model.parametrization import perturb_bodies
from dynid.model.urdf_writer import write_identified_urdf
from dynid.simulation.measurement import Measurement
from dynid.simulation.simulator import default_setpoint, simulate

GOAL_SECONDS = 3.0
GOAL_REGRESSOR = 1.5


def end_to_end(urdf, log, out, repeats):
    times, cpu, report = [], [], None
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        report = identify_robot(urdf, [log], out=out)
        times.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return times, cpu, report


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--duration", type=float, default=60.0)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    robot = load_robot("ur5")
    meas = Measurement(bits=18, noise=0.0, position_noise=0.0, torque_noise=0.05)
    sp = default_setpoint(robot, "fourier", args.duration, seed=1)
    log = simulate(robot, sp, args.duration, measurement=meas, seed=1)
    print(f"load average {os.getloadavg()[0]:.2f} (2-core machine shared with other jobs)")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        npz = write_log(log, tmp / "ur5.npz")
        urdf = tmp / "perturbed.urdf"
        write_identified_urdf(robot.model_path, urdf, robot, perturb_bodies(robot.model, seed=5))
        out = tmp / "identified.urdf"
        times, cpu, report = end_to_end(urdf, npz, out, args.repeats)
        limited = min(times)
        # dynid._util.threads.serial_blas imports threadpool_limits at each call: make it a no-op.
        original = threadpoolctl.threadpool_limits
        threadpoolctl.threadpool_limits = lambda *a, **k: contextlib.nullcontext()
        try:
            threaded_times, _, _ = end_to_end(urdf, npz, out, max(1, args.repeats // 2))
        finally:
            threadpoolctl.threadpool_limits = original
        r = report.result
        print(
            f"\n1. end to end, {args.duration:.0f} s UR5 log at 1 kHz ({log.n_samples} samples): "
            f"filter {r.filter_name} chosen from {len(r.filter_selection.candidates)} candidates, "
            f"{r.n_samples} samples used, method {r.method}"
        )
        print(
            f"   wall: best {limited:.2f} s of {', '.join(f'{t:.2f}' for t in times)} "
            f"(engine {r.seconds:.2f} s) -> {limited / GOAL_SECONDS:.2f} x the {GOAL_SECONDS} s "
            "goal"
        )
        print(
            f"   CPU time of this process: best {min(cpu):.2f} s -> "
            f"{min(cpu) / GOAL_SECONDS:.2f} x "
            "the goal (what a quiet machine's wall time would be, single-threaded)"
        )
        print(
            f"   with OpenBLAS's default threads: best {min(threaded_times):.2f} s "
            f"({min(threaded_times) / limited:.1f} x slower)"
        )

        # 2. Regressor assembly on the samples the identification used.
        samples = filter_logs([log], r.filter, stride=r.stride)
        model = load_robot(urdf).model
        data = model.createData()
        q, dq, ddq = (np.ascontiguousarray(a) for a in (samples.q, samples.dq, samples.ddq))
        regress = pin.computeJointTorqueRegressor

        def bare():
            for a, b, c in zip(q, dq, ddq, strict=True):
                regress(model, data, a, b, c)

        def ours():
            joint_torque_regressor(model, data, q, dq, ddq)

        t_bare, t_ours = [], []
        for _ in range(max(5, 2 * args.repeats + 1)):
            for fn, acc in ((bare, t_bare), (ours, t_ours)):
                start = time.perf_counter()
                fn()
                acc.append(time.perf_counter() - start)
        mb, mo = float(np.median(t_bare)), float(np.median(t_ours))
        print(
            f"\n2. regressor assembly, K = {q.shape[0]} samples x {model.nv} joints: "
            f"{1e6 * mo / q.shape[0]:.2f} us/sample against {1e6 * mb / q.shape[0]:.2f} us/sample "
            f"for the bare loop -> ratio {mo / mb:.2f} (goal <= {GOAL_REGRESSOR})"
        )


if __name__ == "__main__":
    main()
