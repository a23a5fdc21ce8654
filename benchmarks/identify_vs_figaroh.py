"""dynid identify against FIGAROH 1.0.2 on the same UR5 log: time and held-out accuracy.

Scenario (the acceptance tests' UR5, as in ``identify_urdf.py``): 1 kHz logs of the Fourier
set-point, 2^18 counts per turn, torque noise σ = 0.05 N·m; a training log (set-point and noise
seed 1) and a held-out log (seed 2) of ``--duration`` s each; the input URDF is the UR5 with
every body perturbed (``perturb_bodies(seed=5)``). The training CSV holds only ``t``, ``q_*``,
``tau_*``; the held-out CSV also the simulator's truth columns.

(a) dynid: ``dynid identify --urdf perturbed.urdf train.csv --out id.urdf --validate held.csv
    --report r.json`` as a whole command in a subprocess (interpreter start, imports, automatic
    filter choice, URDF and report writes included). Its report's held-out figures
    (``validation_total``: predicted against measured torque through dynid's filter) are printed.
(b) FIGAROH: its headline identification recipe, run by this script in a subprocess
    (``--figaroh-worker``): a ``BaseIdentification`` subclass reads the same CSVs (pandas, as
    FIGAROH's examples do) into a ``TrajectoryData``; FIGAROH's pipeline then median- and
    Butterworth-filters the positions (``signal_processing``: 4th order, ``--figaroh-cutoff``,
    default 10 Hz: of 5, 10, 20, 30 and 50 Hz the one whose accelerations came closest to the
    simulator's on this log, i.e. FIGAROH's one setting tuned with the truth known),
    takes velocities and accelerations by ``numpy.gradient``, builds the regressor, decimates it
    and the torques (``solve(decimate=True, decimation_factor=10)``), fits the base parameters by
    weighted least squares (``wls=True``), runs the physically consistent direct LMI fit
    (``select_stage: physical_fit``, cvxopt through picos) and exports the URDF
    (``export_urdf``). Samples within ``--figaroh-edge`` s of either end are masked out of the fit
    (``TrajectoryData.mask``: filtered first, rows dropped after), since the zero-phase filter's
    end transients otherwise dominate the fit and the LMI solve fails. The held-out log is given
    as ``validation_data_file``, as dynid gets ``--validate``. The time counted is FIGAROH's own
    compute, from loading the URDF and reading the CSVs to the written URDF; importing figaroh
    (and the modules it loads lazily: scipy.signal, picos, cvxopt, ...) is excluded, done before
    the clock starts.

Accuracy, computed here the same way for both (and for the input URDF): each identified URDF is
loaded with ``dynid.load_robot``, RNEA torques are computed along the held-out log's ground truth
(``qtrue_``, ``dq_``, ``ddq_`` columns) and compared with its noise-free torque (``tautrue_``):
relative RMS (all joints pooled) and the worst joint's NRMSE.

Printed: wall times (best of ``--repeats``, dynid and FIGAROH runs interleaved), CPU time and peak
memory of each child (read by a small wrapper process that starts it: its ``RUSAGE_CHILDREN``),
the ratio dynid / FIGAROH (goal <= 1), both accuracies, the load average (2-core machine shared
with other jobs: CPU time is the steadier figure).

FIGAROH is not a dependency of dynid. Install it to run this benchmark:
``pip install figaroh==1.0.2`` into this environment, or, if its requirements clash, into a
separate venv (``python -m venv /path/venv-figaroh && /path/venv-figaroh/bin/pip install
figaroh==1.0.2 pin``) and pass ``--figaroh-python /path/venv-figaroh/bin/python``.

Run: PYTHONPATH=src python benchmarks/identify_vs_figaroh.py [--duration 30] [--repeats 1]
"""

# The worker half of this script runs in FIGAROH's interpreter, which need not have dynid: only
# the standard library and numpy are imported at module level; dynid inside the parent's
# functions, FIGAROH inside the worker's.

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

FIGAROH_VERSION = "1.0.2"
GOAL_RATIO = 1.0
TRAIN_SEED, HELD_SEED, PERTURB_SEED = 1, 2, 5
MEASUREMENT = {"bits": 18, "noise": 0.0, "position_noise": 0.0, "torque_noise": 0.05}
# The issue's figures for today's main, for comparison.
ISSUE_FIGURES = "dynid 6-7 s, FIGAROH 2.3 s; dynid held-out 0.013 % overall / 3.8 % worst joint"

INSTALL_HINT = (
    f"FIGAROH is not installed for {{python}} (or it does not run): install it with 'pip install "
    f"figaroh=={FIGAROH_VERSION}' (into this environment), or into a separate venv "
    f"('python -m venv VENV && VENV/bin/pip install figaroh=={FIGAROH_VERSION} pin') and pass "
    "--figaroh-python VENV/bin/python. FIGAROH is only needed by this benchmark, not by dynid."
)


# --------------------------------------------------------------------------------------------
# Children: wall time, CPU time and peak memory of one subprocess
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Child:
    """One finished subprocess."""

    returncode: int
    wall: float  # [s]
    cpu: float  # user + system of the child (and its waited-for children) [s]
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


def _tail(path: Path, lines: int = 15) -> str:
    text = path.read_text(errors="replace").splitlines()
    return "\n".join("    " + line for line in text[-lines:])


# --------------------------------------------------------------------------------------------
# FIGAROH worker (runs in FIGAROH's interpreter)
# --------------------------------------------------------------------------------------------

_CONFIG = """\
# dynid benchmark: FIGAROH identification of the UR5 (rigid bodies only)
schema_version: "2.0"
robot:
  name: ur5
  properties:
    joints:
      active_joints: [{joints}]
    coupling:
      has_coupled_wrist: false
tasks:
  identification:
    problem:
      use_joint_torques: true
      include_external_forces: false
      model_components:
        friction: false
        actuator_inertia: false
        joint_offset: false
    signal_processing:
      sampling_frequency: {rate}
      cutoff_frequency: {cutoff}
      filter_type: butterworth
      filter_order: 4
      differentiation_method: gradient
    select_stage: physical_fit
    data:
      validation_data_file: "{held}"
"""

# Modules FIGAROH imports inside its functions: imported before the clock starts.
_LAZY_MODULES = (
    "figaroh.identification",
    "figaroh.identification.physical_fit",
    "figaroh.identification.selection",
    "figaroh.tools.qrdecomposition",
    "figaroh.tools.stages",
    "figaroh.tools.provenance",
    "figaroh.tools.urdf_exporter",
    "figaroh.utils.results_manager",
    "figaroh.data.trajectory",
    "figaroh.tools.robot",
    "scipy.signal",
    "scipy.stats",
    "picos",
    "cvxopt",
    "pandas",
)
# Loaded on first use by cvxopt's solvers and pandas' CSV reader (pyarrow only if installed).
_LAZY_OPTIONAL = ("cvxopt.misc", "cvxopt.misc_solvers", "pyarrow.pandas_compat")


def figaroh_worker(spec_path: Path) -> int:
    """Identify with FIGAROH as described in the module docstring; write timings as JSON."""
    import importlib
    import logging
    from importlib.metadata import version

    spec = json.loads(spec_path.read_text())
    import_start = time.perf_counter()
    for name in _LAZY_MODULES:
        importlib.import_module(name)
    for name in _LAZY_OPTIONAL:
        try:
            importlib.import_module(name)
        except ImportError:
            pass
    import_seconds = time.perf_counter() - import_start
    logging.basicConfig(level=logging.WARNING)

    import pandas as pd
    from figaroh.data.trajectory import TrajectoryData
    from figaroh.identification import BaseIdentification
    from figaroh.tools.robot import load_robot as figaroh_load_robot

    joints = list(spec["joints"])
    edge = int(spec["edge_samples"])
    times: dict[str, float] = {}

    class UR5Identification(BaseIdentification):
        """The per-robot subclass FIGAROH's workflow asks for: reads a dynid CSV."""

        def load_trajectory_data(self, data_source=None):
            start = time.perf_counter()
            frame = pd.read_csv(data_source or spec["train_csv"], float_precision="round_trip")
            t = frame["t"].to_numpy(dtype=float)
            mask = np.ones(t.size, dtype=bool)
            mask[:edge] = False
            mask[t.size - edge :] = False
            data = TrajectoryData(
                t=t,
                joint_names=tuple(joints),
                q=frame[[f"q_{j}" for j in joints]].to_numpy(dtype=float),
                effort=frame[[f"tau_{j}" for j in joints]].to_numpy(dtype=float),
                effort_kind="joint_torque",
                effort_unit="N·m",
                mask=mask,
            )
            times["read_csv"] = times.get("read_csv", 0.0) + time.perf_counter() - start
            return data

    before = set(sys.modules)
    cpu0, t0 = time.process_time(), time.perf_counter()
    robot = figaroh_load_robot(spec["urdf"], package_dirs=spec["package_dirs"], load_by_urdf=True)
    t1 = time.perf_counter()
    ident = UR5Identification(robot, spec["config"])
    cfg = ident.identif_config
    cfg["act_Jid"] = [ident.model.getJointId(j) for j in joints]
    cfg["act_J"] = [ident.model.joints[i] for i in cfg["act_Jid"]]
    cfg["act_idxq"] = [j.idx_q for j in cfg["act_J"]]
    cfg["act_idxv"] = [j.idx_v for j in cfg["act_J"]]
    t2 = time.perf_counter()
    ident.initialize()
    t3 = time.perf_counter()
    ident.solve(
        decimate=True,
        decimation_factor=int(spec["decimation"]),
        plotting=False,
        save_results=False,
        html_report=False,
        wls=True,
    )
    t4 = time.perf_counter()
    error = None
    try:
        ident.export_urdf(spec["urdf"], spec["out"])
    except ValueError as exc:
        error = str(exc)
    t5, cpu5 = time.perf_counter(), time.process_time()
    physical = ident.result.get("physical_fit", {})
    result = {
        "figaroh_version": version("figaroh"),
        "import_seconds_excluded": import_seconds,
        "seconds": {
            "total": t5 - t0,
            "load_robot": t1 - t0,
            "configure": t2 - t1,
            "initialize": t3 - t2,
            "solve": t4 - t3,
            "export": t5 - t4,
            "read_csv (inside initialize)": times.get("read_csv", 0.0),
            "physical_fit (inside solve)": physical.get("runtime_s"),
        },
        "cpu": cpu5 - cpu0,
        "rows": len(ident.tau_noised),
        "base_parameters": len(ident.phi_base),
        "physical_fit": {k: physical.get(k) for k in ("status", "reason", "solver_status")},
        "export_error": error,
        "modules_imported_while_timed": sorted(set(sys.modules) - before),
    }
    Path(spec["result"]).write_text(json.dumps(result, indent=2))
    return 0


# --------------------------------------------------------------------------------------------
# Parent: scenario, runs, accuracy
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Accuracy:
    """Held-out torque error of one model against the noise-free torques."""

    joints: tuple[str, ...]
    nrmse: np.ndarray  # per joint (fraction)
    relative_rms: float  # all joints pooled (fraction)

    @property
    def worst(self) -> tuple[str, float]:
        j = int(np.argmax(self.nrmse))
        return self.joints[j], float(self.nrmse[j])


def heldout_accuracy(urdf: Path | str, log) -> Accuracy:
    """RNEA of ``urdf`` along ``log``'s true q, dq, ddq against its true torques."""
    import pinocchio as pin

    from dynid import load_robot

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


def scenario_log(robot, duration: float, seed: int, cache: Path):
    """The simulated UR5 log of one seed, from ``cache`` if it is there (NPZ, with truth)."""
    from dynid.logs import read_log, write_log
    from dynid.simulation.measurement import Measurement
    from dynid.simulation.simulator import default_setpoint, simulate

    path = cache / f"ur5_fourier_{duration:g}s_seed{seed}.npz"
    if path.exists():
        return read_log(path)
    start = time.perf_counter()
    setpoint = default_setpoint(robot, "fourier", duration, seed=seed)
    log = simulate(robot, setpoint, duration, measurement=Measurement(**MEASUREMENT), seed=seed)
    write_log(log, path)
    print(f"  simulated {duration:g} s (seed {seed}) in {time.perf_counter() - start:.1f} s")
    return log


def measured_only(log):
    """The log as a robot gives it: no velocities, accelerations or truth columns."""
    return replace(log, dq=None, ddq=None, q_true=None, tau_true=None)


def package_dir(model_path: Path) -> str:
    """The directory holding ``example-robot-data`` (for the URDF's package:// meshes)."""
    for parent in Path(model_path).resolve().parents:
        if parent.name == "example-robot-data":
            return str(parent.parent)
    return str(Path(model_path).resolve().parent)


def figaroh_available(python: str) -> str | None:
    """FIGAROH's version in ``python``'s environment, None if it is not installed."""
    try:
        probe = subprocess.run(
            [python, "-c", "import importlib.metadata as m; print(m.version('figaroh'))"],
            capture_output=True,
            text=True,
            check=False,
        )
    except OSError:
        return None
    return probe.stdout.strip() if probe.returncode == 0 else None


def _pct(x: float | None) -> str:
    return "n/a" if x is None else f"{100 * x:.4g} %"


def _times(xs: list[float]) -> str:
    return ", ".join(f"{x:.2f}" for x in xs)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=30.0, help="log length [s]")
    parser.add_argument("--repeats", type=int, default=1, help="runs of each tool (best kept)")
    parser.add_argument(
        "--figaroh-python",
        default=sys.executable,
        help="interpreter with FIGAROH installed (default: this one)",
    )
    parser.add_argument(
        "--figaroh-cutoff", type=float, default=10.0, help="FIGAROH's Butterworth cutoff [Hz]"
    )
    parser.add_argument(
        "--figaroh-edge",
        type=float,
        default=0.25,
        help="seconds at either end masked out of FIGAROH's fit (filter transients)",
    )
    parser.add_argument("--figaroh-decimation", type=int, default=10)
    parser.add_argument(
        "--no-validate",
        action="store_true",
        help="give neither tool the held-out log (identification alone; accuracy still computed)",
    )
    parser.add_argument("--cache", type=Path, help="keep the simulated logs here for later runs")
    parser.add_argument("--json", type=Path, help="also write the figures as JSON")
    parser.add_argument("--figaroh-worker", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.figaroh_worker is not None:
        return figaroh_worker(args.figaroh_worker)

    version = figaroh_available(args.figaroh_python)
    if version is None:
        sys.exit(INSTALL_HINT.format(python=args.figaroh_python))
    if version != FIGAROH_VERSION:
        print(f"note: FIGAROH {version} found; this benchmark was written for {FIGAROH_VERSION}")

    import warnings

    from dynid import load_robot
    from dynid.logs import write_log
    from dynid.model.parametrization import perturb_bodies
    from dynid.model.urdf_writer import write_identified_urdf

    warnings.simplefilter("ignore")
    with tempfile.TemporaryDirectory(prefix="dynid-vs-figaroh-") as tmp:
        tmp = Path(tmp)
        cache = args.cache or tmp
        cache.mkdir(parents=True, exist_ok=True)
        print(f"load average {os.getloadavg()} (2-core machine shared with other jobs)")
        robot = load_robot("ur5")
        train = scenario_log(robot, args.duration, TRAIN_SEED, cache)
        held = scenario_log(robot, args.duration, HELD_SEED, cache)
        train_csv = write_log(measured_only(train), tmp / "train.csv")
        held_csv = write_log(held, tmp / "held.csv")
        perturbed = tmp / "perturbed.urdf"
        write_identified_urdf(
            robot.model_path, perturbed, robot, perturb_bodies(robot.model, seed=PERTURB_SEED)
        )
        rate = 1.0 / train.dt
        edge = round(args.figaroh_edge * rate)
        config = tmp / "figaroh.yaml"
        config.write_text(
            _CONFIG.format(
                joints=", ".join(robot.joint_names),
                rate=rate,
                cutoff=args.figaroh_cutoff,
                held="" if args.no_validate else held_csv,
            )
        )

        dynid_runs, figaroh_runs, reports, results = [], [], [], []
        for i in range(args.repeats):
            out = tmp / f"dynid_{i}"
            cmd = [sys.executable, "-m", "dynid", "identify", "--urdf", str(perturbed)]
            cmd += [str(train_csv), "--out", str(out.with_suffix(".urdf"))]
            cmd += ["--report", str(out.with_suffix(".json"))]
            if not args.no_validate:
                cmd += ["--validate", str(held_csv)]
            child = run_child(cmd, out, cwd=tmp)
            if child.returncode != 0:
                print(f"dynid identify failed (exit {child.returncode}):\n{_tail(child.stderr)}")
                return 1
            dynid_runs.append(child)
            reports.append(json.loads(out.with_suffix(".json").read_text()))

            out = tmp / f"figaroh_{i}"
            spec = {
                "train_csv": str(train_csv),
                "urdf": str(perturbed),
                "package_dirs": package_dir(robot.model_path),
                "config": str(config),
                "joints": list(robot.joint_names),
                "edge_samples": edge,
                "decimation": args.figaroh_decimation,
                "out": str(out.with_suffix(".urdf")),
                "result": str(out.with_suffix(".json")),
            }
            spec_path = out.with_suffix(".spec.json")
            spec_path.write_text(json.dumps(spec))
            worker = [args.figaroh_python, str(Path(__file__).resolve())]
            child = run_child([*worker, "--figaroh-worker", str(spec_path)], out, cwd=tmp)
            if child.returncode != 0:
                print(f"FIGAROH run failed (exit {child.returncode}):\n{_tail(child.stderr)}")
                return 1
            figaroh_runs.append(child)
            results.append(json.loads(out.with_suffix(".json").read_text()))

        best_d = min(range(args.repeats), key=lambda k: dynid_runs[k].wall)
        best_f = min(range(args.repeats), key=lambda k: results[k]["seconds"]["total"])
        report, result = reports[best_d], results[best_f]
        d_wall = dynid_runs[best_d].wall
        f_wall = result["seconds"]["total"]

        print(
            f"\nUR5, {args.duration:g} s at {rate:.0f} Hz ({train.n_samples} samples) per log; "
            f"Fourier set-point seeds {TRAIN_SEED} (training) / {HELD_SEED} (held-out); "
            f"input URDF perturb_bodies(seed={PERTURB_SEED}); held-out log "
            + ("given to neither tool" if args.no_validate else "given to both as validation")
        )
        print(f"(the issue's figures: {ISSUE_FIGURES})")
        print("\n(a) dynid identify, whole command in a subprocess:")
        print(
            f"    wall: best {d_wall:.2f} s of {_times([c.wall for c in dynid_runs])} "
            f"(load average at start {_times([c.load for c in dynid_runs])})"
        )
        print(
            f"    CPU of the child: {_times([c.cpu for c in dynid_runs])} s; "
            f"peak memory {dynid_runs[best_d].max_rss / 1e9:.2f} GB"
        )
        secs = report["seconds"]
        print(
            f"    inside the command (report 'seconds'): total {secs['total']:.2f} s, "
            f"identification {secs['identification']:.2f} s; the rest of the wall time is the "
            "interpreter start and imports"
        )
        val = report["validation_total"]
        print(f"    filter {report['filter']['name']}, {report['n_samples']} samples used")
        if val is not None:
            worst = max(val["joints"], key=lambda j: j["nrmse"] or 0.0)
            print(
                f"    its report on the held-out log (vs measured torque through dynid's "
                f"filter): relative RMS {_pct(val['relative_rms'])}, worst joint NRMSE "
                f"{_pct(val['worst_nrmse'])} ({worst['name']}); vs the noise-free torque "
                f"{_pct(val.get('truth_relative_rms'))} / {_pct(val.get('truth_worst_nrmse'))}"
            )

        s = result["seconds"]
        print(f"\n(b) FIGAROH {result['figaroh_version']} headline recipe, in a subprocess:")
        print(
            f"    compute (imports excluded): best {f_wall:.2f} s of "
            f"{_times([r['seconds']['total'] for r in results])} = load_robot "
            f"{s['load_robot']:.2f} + configure {s['configure']:.2f} + initialize "
            f"{s['initialize']:.2f} (read CSVs {s['read_csv (inside initialize)']:.2f}) + solve "
            f"{s['solve']:.2f} (LMI fit {s['physical_fit (inside solve)'] or 0.0:.2f}) + export "
            f"{s['export']:.2f}"
        )
        print(
            f"    CPU of the compute: {_times([r['cpu'] for r in results])} s; whole subprocess "
            f"wall {_times([c.wall for c in figaroh_runs])} s, CPU "
            f"{_times([c.cpu for c in figaroh_runs])} s, peak memory "
            f"{figaroh_runs[best_f].max_rss / 1e9:.2f} GB (imports excluded from the compute: "
            f"{result['import_seconds_excluded']:.1f} s)"
        )
        lazy = result["modules_imported_while_timed"]
        print(
            f"    {result['rows']} fitted rows, {result['base_parameters']} base parameters; "
            f"physical fit: {result['physical_fit']['status']} ({result['physical_fit']['reason']})"
            f"; modules first imported while timed: {len(lazy)}"
            + (f" ({', '.join(lazy[:6])}{', ...' if len(lazy) > 6 else ''})" if lazy else "")
        )
        if result["export_error"]:
            print(f"    URDF export failed: {result['export_error']}")

        ratio = d_wall / f_wall
        cpu_ratio = min(c.cpu for c in dynid_runs) / min(r["cpu"] for r in results)
        print(
            f"\nratio dynid / FIGAROH: {ratio:.2f} (whole dynid command / FIGAROH compute, best "
            f"walls; goal <= {GOAL_RATIO:g}); {secs['total'] / f_wall:.2f} for dynid's in-command "
            f"time; CPU {cpu_ratio:.2f} (dynid child / FIGAROH compute)"
        )

        models = {"input URDF (perturbed)": perturbed, "truth (check)": robot.model_path}
        models["dynid"] = tmp / f"dynid_{best_d}.urdf"
        if not result["export_error"]:
            models["FIGAROH"] = tmp / f"figaroh_{best_f}.urdf"
        accuracy = {name: heldout_accuracy(path, held) for name, path in models.items()}
        print(
            f"\nheld-out accuracy: RNEA along the held-out truth (qtrue, dq, ddq; "
            f"{held.n_samples} samples) against the noise-free torque, NRMSE per joint [%]"
        )
        joints = accuracy["dynid"].joints
        print(
            f"  {'model':<24}{'relative RMS':>14}{'worst joint':>13}  "
            + "".join(f"{j[:11]:>12}" for j in joints)
        )
        for name, acc in accuracy.items():
            print(
                f"  {name:<24}{_pct(acc.relative_rms):>14}{_pct(acc.worst[1]):>13}  "
                + "".join(f"{100 * x:>12.4g}" for x in acc.nrmse)
            )
        if args.json:
            summary = {
                "duration": args.duration,
                "load_average": os.getloadavg(),
                "dynid": {
                    "wall": [c.wall for c in dynid_runs],
                    "cpu": [c.cpu for c in dynid_runs],
                    "max_rss": [c.max_rss for c in dynid_runs],
                    "report_seconds": [r["seconds"] for r in reports],
                    "report_validation_total": val
                    and {k: v for k, v in val.items() if k != "joints"},
                },
                "figaroh": {"runs": results, "wall": [c.wall for c in figaroh_runs]},
                "ratio": ratio,
                "cpu_ratio": cpu_ratio,
                "accuracy": {
                    name: {
                        "relative_rms": acc.relative_rms,
                        "worst_joint": acc.worst[0],
                        "worst_nrmse": acc.worst[1],
                        "nrmse": dict(zip(acc.joints, acc.nrmse.tolist(), strict=True)),
                    }
                    for name, acc in accuracy.items()
                },
            }
            args.json.write_text(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
