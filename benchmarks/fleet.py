"""Fleet identification and Monte Carlo on Dask: speed-up over workers, determinism, 1000 draws.

Goals (issue 15):

1. **Fleet**: 8 UR5 logs of 20 s (two arms, four dates each; arm B's friction raised by half
   after its second date) plus one corrupt log: 8 result rows and 1 error row; 2 workers at
   least 1.6x faster than 1 on the 2-core machine; identical parameter columns for 1 and 2
   workers. Each run is timed whole (``run_fleet``: manifest, a new ``LocalCluster`` started
   and closed, the identifications with the default options — automatic friction terms and
   filter, consistent method — the tables, drift and plots).
2. **Monte Carlo**: ``--draws`` (default 1000) noise draws of the arm4 paper case identified
   with the fixed regressive filter on 2 workers in under 10 minutes, and its medians equal to
   a serial run (``workers=0``) of ``--serial-draws`` draws (default: all of them).

Run: ``PYTHONPATH=src python benchmarks/fleet.py [--draws 1000] [--serial-draws N]
[--skip-fleet] [--skip-montecarlo]``
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

import pandas as pd

from dynid.fleet import run_fleet, run_montecarlo
from dynid.logs import write_log
from dynid.model.robot import load_robot
from dynid.simulation.simulator import default_setpoint, simulate

ARMS = {"armA": 1.0, "armB": 1.0}
DATES = ("2026-01-05", "2026-02-05", "2026-03-05", "2026-04-05")
DURATION = 20.0  # [s]
VISCOUS, COULOMB = 0.8, 1.5  # [N·m·s/rad], [N·m]


def make_fleet(root: Path) -> Path:
    """Simulate the 8 logs and a corrupt one; write the manifest; return its path."""
    rows = ["robot,urdf,log,date"]
    seed = 0
    for arm in ARMS:
        for k, date in enumerate(DATES):
            seed += 1
            scale = 1.5 if arm == "armB" and k >= 2 else 1.0
            robot = load_robot("ur5")
            robot.model.damping[:] = VISCOUS * scale
            robot.model.friction[:] = COULOMB * scale
            sp = default_setpoint(robot, "fourier", DURATION, seed=seed)
            name = f"{arm}_{date}.csv"
            write_log(simulate(robot, sp, DURATION, seed=seed), root / name)
            rows.append(f"{arm},ur5,{name},{date}")
    (root / "corrupt.csv").write_text("t,q_shoulder_pan_joint,tau_shoulder_pan_joint\n0,1\n")
    rows.append("armC,ur5,corrupt.csv,2026-01-05")
    manifest = root / "manifest.csv"
    manifest.write_text("\n".join(rows) + "\n")
    return manifest


def fleet(root: Path, repeat: int) -> None:
    t0 = time.perf_counter()
    manifest = root / "manifest.csv"
    if manifest.exists():  # --keep DIR of an earlier run: the same logs
        print(f"reusing the logs of {manifest}")
    else:
        manifest = make_fleet(root)
        print(f"simulated 8 UR5 logs of {DURATION:g} s in {time.perf_counter() - t0:.1f} s")
    times: dict[int, list[float]] = {1: [], 2: []}
    frames = {}
    for k in range(repeat):
        for workers in (1, 2):
            out = root / f"out{workers}_{k}"
            if out.exists():
                shutil.rmtree(out)  # a fresh run, nothing to resume
            print(f"load average before {workers} worker(s): {os.getloadavg()[0]:.2f}")
            t0 = time.perf_counter()
            result = run_fleet(manifest, out, workers=workers)
            times[workers].append(time.perf_counter() - t0)
            busy = sum(r.seconds for r in result.records)
            cpu = sum(r.cpu_seconds for r in result.records)
            print(
                f"{workers} worker(s): {times[workers][-1]:.1f} s wall; identifications: "
                f"{busy:.1f} s wall summed over items, {cpu:.1f} s CPU"
            )
            frames[workers] = pd.read_parquet(out / "results.parquet")
    print(result.summary())
    frame = frames[2]
    ok = int((frame["status"] == "ok").sum())
    errors = int((frame["status"] == "error").sum())
    print(f"rows: {ok} ok, {int((frame['status'] == 'refused').sum())} refused, {errors} error")
    params = [c for c in frame.columns if "." in c]
    same = frames[1][params].equals(frames[2][params])
    print(f"identical parameter columns for 1 and 2 workers ({len(params)} columns): {same}")
    best = {w: min(t) for w, t in times.items()}
    speedup = best[1] / best[2]
    print(
        f"best of {repeat}: 1 worker {best[1]:.1f} s, 2 workers {best[2]:.1f} s; speed-up "
        f"{speedup:.2f}x (goal >= 1.6x)"
    )
    drift_report(pd.read_csv(root / "out2_0" / "drift.csv"))
    print(
        f"GOAL fleet: 8 ok + 1 error: {ok == 8 and errors == 1}; identical: {same}; "
        f"speed-up >= 1.6: {speedup >= 1.6}"
    )


def drift_report(drift: pd.DataFrame) -> None:
    """Flags of drift.csv on the one changed pair (arm B, dates 2 -> 3) and the unchanged ones."""
    changed = (drift["robot"] == "armB") & (drift["date_from"] == DATES[1])
    for label, rows in (("raised friction", drift[changed]), ("unchanged", drift[~changed])):
        z = rows["z"]
        print(
            f"drift, {label}: {int(rows['flagged'].sum())} of {len(rows)} comparisons flagged "
            f"(z median {z.median():.2f}, max {z.max():.1f})"
        )


def montecarlo(draws: int, serial_draws: int) -> None:
    method = ["regressive-rectangular"]
    print(f"load average before the Monte Carlo: {os.getloadavg()[0]:.2f}")
    dask = run_montecarlo(draws, method, workers=2)
    print(dask.summary())
    print(f"{draws} draws on 2 workers: {dask.seconds:.1f} s (goal < 600 s)")
    serial = run_montecarlo(serial_draws, method, workers=0)
    print(serial.summary())
    print(f"{serial_draws} draws serially (this process): {serial.seconds:.1f} s")
    same_rows = [r.theta for r in dask.rows[:serial_draws]] == [r.theta for r in serial.rows]
    print(f"the first {serial_draws} draws identical draw by draw: {same_rows}")
    if serial_draws == draws:
        a, b = dask.summaries[0], serial.summaries[0]
        same = (a.median, a.q25, a.q75) == (b.median, b.q25, b.q75)
        print(f"medians and quartiles equal to the serial run: {same}")
    print(f"GOAL Monte Carlo: {draws} draws < 600 s: {dask.seconds < 600}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--draws", type=int, default=1000)
    parser.add_argument("--serial-draws", type=int, default=None)
    parser.add_argument("--skip-fleet", action="store_true")
    parser.add_argument("--skip-montecarlo", action="store_true")
    parser.add_argument("--repeat", type=int, default=1, help="fleet runs per worker count")
    parser.add_argument("--keep", metavar="DIR", help="work in DIR (kept) instead of a temp dir")
    args = parser.parse_args()
    print(f"CPUs: {os.cpu_count()}")
    if not args.skip_fleet:
        if args.keep:
            Path(args.keep).mkdir(exist_ok=True)
            fleet(Path(args.keep), args.repeat)
        else:
            with tempfile.TemporaryDirectory(prefix="dynid-fleet-") as tmp:
                fleet(Path(tmp), args.repeat)
    if not args.skip_montecarlo:
        serial = args.draws if args.serial_draws is None else args.serial_draws
        montecarlo(args.draws, min(serial, args.draws))


if __name__ == "__main__":
    main()
