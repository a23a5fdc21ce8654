"""Cost of ``dynid identify`` as the log grows: 1 kHz, 6-joint UR5 logs of 60 s, 5 min, 20 min.

Each log is the acceptance tests' UR5 scenario (Fourier set-point of the log's length, seed 1,
2^18 counts per turn, torque noise σ = 0.05 N·m), written as a CSV with only ``t``, ``q_<joint>``,
``tau_<joint>`` (what a robot gives). ``dynid identify --urdf perturbed.urdf LOG.csv --out
id.urdf`` runs on each in a subprocess (input URDF: the UR5 with ``perturb_bodies(seed=5)``), and
on the first 60 s of each longer log. Measured per child, by a small wrapper process that
starts it and reads its own ``RUSAGE_CHILDREN`` (a child forked from this benchmark, which holds
the simulated logs, would report this process's memory as its own): wall time, CPU time (user +
system) and peak resident memory.

Accuracy of each identified URDF, on one fixed held-out 30 s log (seed 2): RNEA torques along its
ground truth (``q_true``, ``dq``, ``ddq``) against its noise-free torques ``tau_true``, relative
RMS (all joints pooled) and the worst joint's NRMSE.

Goals: for the 20-minute log peak memory <= 0.8 GB and wall time <= 25 s; time linear in the log's
length (printed: seconds per minute of log, and the exponent of a power-law fit); never less
accurate than identifying from a part (the first 60 s) of the same log. The 2-core machine is
shared with other jobs: the load average is printed with every run, and CPU time is the steadier
figure.

Simulating 20 minutes takes a few minutes: ``--cache DIR`` keeps the logs for later runs (default:
a temporary directory).

Run: PYTHONPATH=src python benchmarks/identify_long_logs.py [--lengths 60,5min,20min]
[--cache DIR]
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from dynid import load_robot
from dynid.logs import read_log, write_log
from dynid.model.parametrization import perturb_bodies
from dynid.model.urdf_writer import write_identified_urdf
from dynid.simulation.measurement import Measurement
from dynid.simulation.simulator import default_setpoint, simulate

GOAL_MEMORY = 0.8e9  # [bytes], for the 20-minute log
GOAL_SECONDS = 25.0  # for the 20-minute log
GOAL_LENGTH = 1200.0  # [s]
TRAIN_SEED, HELD_SEED, PERTURB_SEED = 1, 2, 5
HELD_DURATION = 30.0  # [s]
MEASUREMENT = {"bits": 18, "noise": 0.0, "position_noise": 0.0, "torque_noise": 0.05}
# The issue's figures for today's main: length -> (wall [s], peak memory [GB]).
ISSUE_FIGURES = {60.0: (7.6, 0.43), 300.0: (18.6, 1.6), 1200.0: (58.0, 5.9)}


@dataclass(frozen=True)
class Child:
    """One finished subprocess."""

    returncode: int
    wall: float  # [s]
    cpu: float  # user + system [s]
    max_rss: float  # peak resident set size [bytes]
    load: float  # 1-minute load average when it started
    stdout: Path
    stderr: Path


# A child forked from this process would report this process's peak memory as its own
# (ru_maxrss: Linux records the high-water mark of the memory image that exec replaces), and this
# process holds the simulated logs. So each command is started by this small wrapper, which
# reports the command's own resource usage (RUSAGE_CHILDREN of a process with one child).
_WRAPPER = """\
import json, resource, subprocess, sys, time
start = time.perf_counter()
code = subprocess.call(sys.argv[2:])
wall = time.perf_counter() - start
u = resource.getrusage(resource.RUSAGE_CHILDREN)
with open(sys.argv[1], "w") as f:
    json.dump({"returncode": code, "wall": wall, "cpu": u.ru_utime + u.ru_stime,
               "max_rss_kb": u.ru_maxrss}, f)
"""


def run_child(cmd: list[str], out: Path, *, cwd: Path | None = None) -> Child:
    """Run ``cmd`` with stdout/stderr to files beside ``out``; its own time and peak memory.

    The command runs in its own session, killed with its wrapper if this process is interrupted.
    """
    stdout, stderr, usage = (out.with_suffix(s) for s in (".stdout", ".stderr", ".usage.json"))
    load = os.getloadavg()[0]
    with stdout.open("wb") as fo, stderr.open("wb") as fe:
        wrapped = [sys.executable, "-c", _WRAPPER, str(usage), *cmd]
        proc = subprocess.Popen(wrapped, stdout=fo, stderr=fe, cwd=cwd, start_new_session=True)
        try:
            proc.wait()
        except BaseException:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            raise
    if proc.returncode != 0:
        raise RuntimeError(f"the wrapper of {cmd[0]} failed (exit {proc.returncode}): {stderr}")
    u = json.loads(usage.read_text())
    return Child(
        returncode=u["returncode"],
        wall=u["wall"],
        cpu=u["cpu"],
        max_rss=u["max_rss_kb"] * 1024.0,  # Linux reports kB
        load=load,
        stdout=stdout,
        stderr=stderr,
    )


@dataclass(frozen=True)
class Accuracy:
    """Held-out torque error of one model against the noise-free torques."""

    joints: tuple[str, ...]
    nrmse: np.ndarray  # per joint (fraction)
    relative_rms: float  # all joints pooled (fraction)

    @property
    def worst(self) -> float:
        return float(np.max(self.nrmse))

    @property
    def worst_joint(self) -> str:
        return self.joints[int(np.argmax(self.nrmse))]


def heldout_accuracy(urdf: Path | str, log) -> Accuracy:
    """RNEA of ``urdf`` along ``log``'s true q, dq, ddq against its true torques."""
    robot = load_robot(urdf)
    model = robot.model
    data = model.createData()
    log = log.select(robot.joint_names)
    pred = np.array(
        [
            pin.rnea(model, data, q, v, a)
            for q, v, a in zip(log.q_true, log.dq, log.ddq, strict=True)
        ]
    )
    res = np.sqrt(np.mean((pred - log.tau_true) ** 2, axis=0))
    ref = np.sqrt(np.mean(log.tau_true**2, axis=0))
    return Accuracy(
        joints=tuple(robot.joint_names),
        nrmse=res / ref,
        relative_rms=float(np.sqrt(np.sum(res**2) / np.sum(ref**2))),
    )


def simulated(robot, duration: float, seed: int):
    """The scenario's log of ``duration`` s (set-point and noise seed ``seed``)."""
    start = time.perf_counter()
    setpoint = default_setpoint(robot, "fourier", duration, seed=seed)
    log = simulate(robot, setpoint, duration, measurement=Measurement(**MEASUREMENT), seed=seed)
    print(f"  simulated {_length(duration)} (seed {seed}) in {time.perf_counter() - start:.0f} s")
    return log


def measured_only(log):
    """The log as a robot gives it: no velocities, accelerations or truth columns."""
    return replace(log, dq=None, ddq=None, q_true=None, tau_true=None)


def training_csvs(robot, duration: float, part: float, cache: Path) -> tuple[Path, Path | None]:
    """CSVs of the ``duration`` s log and of its first ``part`` s (None if not shorter)."""
    stem = f"ur5_fourier_{duration:g}s_seed{TRAIN_SEED}"
    full = cache / f"{stem}.csv"
    first = cache / f"{stem}_first{part:g}s.csv" if part < duration else None
    if full.exists() and (first is None or first.exists()):
        return full, first
    log = measured_only(simulated(robot, duration, TRAIN_SEED))
    start = time.perf_counter()
    write_log(log, full)
    if first is not None:
        write_log(log.slice(0, int(np.searchsorted(log.t, part, side="right"))), first)
    print(f"  wrote {full.name} in {time.perf_counter() - start:.0f} s")
    return full, first


def heldout_log(robot, cache: Path):
    path = cache / f"ur5_fourier_{HELD_DURATION:g}s_seed{HELD_SEED}.npz"
    if path.exists():
        return read_log(path)
    log = simulated(robot, HELD_DURATION, HELD_SEED)
    write_log(log, path)
    return log


def _seconds(text: str) -> float:
    text = text.strip().lower()
    for suffix, scale in (("min", 60.0), ("m", 60.0), ("s", 1.0)):
        if text.endswith(suffix):
            return float(text[: -len(suffix)]) * scale
    return float(text)


def _length(seconds: float) -> str:
    return f"{seconds / 60:g} min" if seconds >= 120 else f"{seconds:g} s"


def _pct(x: float) -> str:
    return f"{100 * x:.4g} %"


@dataclass(frozen=True)
class Run:
    """One identification: the child's figures, its report and the held-out accuracy."""

    length: float  # [s] of log identified from
    samples: int
    child: Child
    accuracy: Accuracy
    report: dict  # the JSON report (--report)

    @property
    def summary(self) -> str:
        r = self.report
        return (
            f"filter {r['filter']['name']}, {r['n_samples']} samples used, in-command "
            f"{r['seconds']['total']:.1f} s (identification {r['seconds']['identification']:.1f} s)"
        )


def identify(perturbed: Path, csv: Path, length: float, held, work: Path) -> Run:
    out = work / f"{csv.stem}_identified"
    cmd = [sys.executable, "-m", "dynid", "identify", "--urdf", str(perturbed), str(csv)]
    cmd += ["--out", str(out.with_suffix(".urdf")), "--report", str(out.with_suffix(".json"))]
    child = run_child(cmd, out)
    if child.returncode != 0:
        tail = "\n".join(child.stderr.read_text(errors="replace").splitlines()[-15:])
        raise SystemExit(f"dynid identify {csv.name} failed (exit {child.returncode}):\n{tail}")
    with csv.open("rb") as f:
        samples = sum(1 for _ in f) - 1
    report = json.loads(out.with_suffix(".json").read_text())
    return Run(length, samples, child, heldout_accuracy(out.with_suffix(".urdf"), held), report)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--lengths",
        default="60,5min,20min",
        help="log lengths, comma-separated, in s or with a unit (s, min); default 60,5min,20min",
    )
    parser.add_argument(
        "--part", type=float, default=60.0, help="also identify from the first PART s [s]"
    )
    parser.add_argument("--no-part", action="store_true", help="skip the first-PART-s runs")
    parser.add_argument("--cache", type=Path, help="keep the simulated logs here for later runs")
    parser.add_argument("--json", type=Path, help="also write the figures as JSON")
    args = parser.parse_args()
    lengths = sorted(_seconds(x) for x in args.lengths.split(",") if x.strip())
    warnings.simplefilter("ignore")

    with tempfile.TemporaryDirectory(prefix="dynid-long-logs-") as tmp:
        work = Path(tmp)
        cache = args.cache or work
        cache.mkdir(parents=True, exist_ok=True)
        print(f"load average {os.getloadavg()} (2-core machine shared with other jobs)")
        robot = load_robot("ur5")
        perturbed = work / "perturbed.urdf"
        write_identified_urdf(
            robot.model_path, perturbed, robot, perturb_bodies(robot.model, seed=PERTURB_SEED)
        )
        held = heldout_log(robot, cache)
        csvs = {}
        for length in lengths:
            full, first = training_csvs(robot, length, args.part, cache)
            csvs[length] = (full, None if args.no_part else first)

        runs: dict[float, tuple[Run, Run | None]] = {}
        for length, (full, first) in csvs.items():
            run = identify(perturbed, full, length, held, work)
            part = identify(perturbed, first, args.part, held, work) if first else None
            runs[length] = (run, part)
            c = run.child
            print(
                f"  {_length(length)}: {c.wall:.1f} s wall, {c.cpu:.1f} s CPU, "
                f"{c.max_rss / 1e9:.2f} GB (load {c.load:.2f})",
                flush=True,
            )
        prior = heldout_accuracy(perturbed, held)

    print(
        f"\ndynid identify on 1 kHz UR5 logs (6 joints; CSV t, q, tau); held-out: one "
        f"{HELD_DURATION:g} s log (seed {HELD_SEED}), {held.n_samples} samples, RNEA along its "
        "truth against the noise-free torque"
    )
    head = (
        f"  {'log':>8} {'samples':>9} {'wall [s]':>9} {'CPU [s]':>8} {'peak [GB]':>10} "
        f"{'load':>5} {'CPU s/min':>10} {'held-out':>10} {'worst joint':>12} "
        f"| {'first ' + _length(args.part) + ': held-out':>18} {'worst':>9}"
    )
    print(head)
    for length, (run, part) in runs.items():
        c, a = run.child, run.accuracy
        if part is not None:
            tail = f"{_pct(part.accuracy.relative_rms):>18} {_pct(part.accuracy.worst):>9}"
        else:
            tail = f"{'(same log)' if length <= args.part else '-':>18} {'':>9}"
        print(
            f"  {_length(length):>8} {run.samples:>9} {c.wall:>9.1f} {c.cpu:>8.1f} "
            f"{c.max_rss / 1e9:>10.2f} {c.load:>5.2f} {c.cpu / (length / 60):>10.2f} "
            f"{_pct(a.relative_rms):>10} {_pct(a.worst):>12} | {tail}"
        )
    for length, (run, part) in runs.items():
        print(f"  {_length(length):>8}: {run.summary}")
        if part is not None:
            print(f"  {'first ' + _length(args.part):>8}: {part.summary}")
    print(
        f"  input URDF (perturbed): held-out {_pct(prior.relative_rms)}, worst joint "
        f"{_pct(prior.worst)}"
    )
    print(
        "  the issue's figures for today's main: "
        + "; ".join(f"{_length(k)} {w:g} s / {m:g} GB" for k, (w, m) in ISSUE_FIGURES.items())
    )

    print("\ngoals:")
    if GOAL_LENGTH in runs:
        c = runs[GOAL_LENGTH][0].child
        print(
            f"  20-minute log: peak memory {c.max_rss / 1e9:.2f} GB (goal <= "
            f"{GOAL_MEMORY / 1e9:g} GB: {c.max_rss / GOAL_MEMORY:.2f} x), wall {c.wall:.1f} s "
            f"(goal <= {GOAL_SECONDS:g} s: {c.wall / GOAL_SECONDS:.2f} x), CPU {c.cpu:.1f} s "
            f"({c.cpu / GOAL_SECONDS:.2f} x)"
        )
    else:
        print("  20-minute log not run (--lengths)")
    if len(runs) >= 2:
        x = np.log(list(runs))
        for name, pick in (("wall", lambda r: r.child.wall), ("CPU", lambda r: r.child.cpu)):
            y = np.log([pick(r) for r, _ in runs.values()])
            slope = float(np.polyfit(x, y, 1)[0])
            per_min = ", ".join(f"{pick(r) / (k / 60):.2f}" for k, (r, _) in runs.items())
            items = list(runs.items())
            steps = ", ".join(
                f"{_length(k0)} -> {_length(k1)} {(pick(r1) - pick(r0)) / ((k1 - k0) / 60):.2f}"
                for (k0, (r0, _)), (k1, (r1, _)) in itertools.pairwise(items)
            )
            print(
                f"  {name} time ~ length^{slope:.2f} (goal: linear, exponent <= 1); "
                f"{name} seconds per minute of log: {per_min}; per added minute: {steps}"
            )
    for length, (run, part) in runs.items():
        if part is None:
            continue
        a, b = run.accuracy, part.accuracy
        ok = a.relative_rms <= b.relative_rms and a.worst <= b.worst
        print(
            f"  {_length(length)} vs its first {_length(args.part)}: held-out "
            f"{_pct(a.relative_rms)} vs {_pct(b.relative_rms)}, worst joint {_pct(a.worst)} "
            f"({a.worst_joint}) vs {_pct(b.worst)} ({b.worst_joint}) -> "
            + ("not less accurate" if ok else "LESS ACCURATE (goal: never)")
        )
    print(f"load average at the end {os.getloadavg()}")

    if args.json:
        summary = {
            "load_average": os.getloadavg(),
            "runs": [
                {
                    "length": length,
                    "part": args.part if part_run is not None else None,
                    **{
                        key: {
                            "samples": r.samples,
                            "wall": r.child.wall,
                            "cpu": r.child.cpu,
                            "max_rss": r.child.max_rss,
                            "load": r.child.load,
                            "relative_rms": r.accuracy.relative_rms,
                            "worst_nrmse": r.accuracy.worst,
                            "worst_joint": r.accuracy.worst_joint,
                            "filter": r.report["filter"]["name"],
                            "samples_used": r.report["n_samples"],
                            "report_seconds": r.report["seconds"],
                        }
                        for key, r in (("full", run), ("first_part", part_run))
                        if r is not None
                    },
                }
                for length, (run, part_run) in runs.items()
            ],
            "input_urdf": {"relative_rms": prior.relative_rms, "worst_nrmse": prior.worst},
        }
        args.json.write_text(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
