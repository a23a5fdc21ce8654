"""Reading a 60 s, 1 kHz, 6-joint log (UR5-sized) in every format, and preparing it.

Baselines: for CSV and UR RTDE records, numpy.loadtxt of the same file (the parse alone); for
NPZ, numpy.load of the arrays; for bags, iterating over the raw messages with rosbags and
deserializing each (what the reader cannot avoid). Ratios = dynid reader / baseline, measured in
one run. Writing CSV is timed against numpy.savetxt (the same bytes).

Run: PYTHONPATH=src python benchmarks/log_readers.py
"""

import tempfile
import time
from pathlib import Path

import numpy as np

from dynid.logs import Log, prepare_logs, read_log, write_log
from dynid.logs.formats.rosbag import write_rosbag

JOINTS = tuple(f"j{i}" for i in range(1, 7))
K = 60_000


def best(fn, repeat=3):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def rtde_record(log, path):
    """The log as a UR RTDE recorder writes it: space-separated, currents, targets too."""
    n = log.n_joints
    fields = ("target_q", "actual_q", "actual_qd", "actual_current", "target_moment")
    header = ["timestamp", *(f"{f}_{i}" for f in fields for i in range(n))]
    dq = np.gradient(log.q, log.t, axis=0)
    rows = np.column_stack([log.t, log.q, log.q, dq, log.tau / 10.0, log.tau])
    np.savetxt(path, rows, fmt="%.10g", header=" ".join(header), comments="")
    return path


def main():
    rng = np.random.default_rng(0)
    t = np.arange(K) * 1e-3
    q = np.sin(np.outer(t, np.arange(1, 7) * 0.3)) + rng.normal(0, 1e-5, (K, 6))
    log = Log(t=t, joint_names=JOINTS, q=q, tau=20 * q + rng.normal(0, 0.05, (K, 6)))
    jitter = Log(t=t + rng.uniform(-0.1, 0.1, K) * 1e-3, joint_names=JOINTS, q=q, tau=log.tau)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        csv = write_log(log, tmp / "log.csv")
        npz = write_log(log, tmp / "log.npz")
        bags = {s: write_rosbag(log, tmp / f"bag_{s}", storage=s) for s in ("mcap", "sqlite3")}
        bags["ros1"] = write_rosbag(log, tmp / "bag.bag", storage="ros1")
        rows = []
        base = best(lambda: np.loadtxt(csv, delimiter=",", skiprows=1))
        rows.append(("CSV", best(lambda: read_log(csv)), base, "np.loadtxt"))
        rtde = rtde_record(log, tmp / "record.txt")
        base = best(lambda: np.loadtxt(rtde, skiprows=1))
        rows.append(("RTDE", best(lambda: read_log(rtde)), base, "np.loadtxt"))
        out = tmp / "written.csv"
        ref = tmp / "savetxt.csv"
        header = ",".join(["t", *(f"{p}_{j}" for p in ("q", "tau") for j in JOINTS)])
        table = np.column_stack([log.t, log.q, log.tau])
        base = best(lambda: np.savetxt(ref, table, fmt="%.17g", delimiter=",", header=header,
                                       comments=""))  # fmt: skip
        rows.append(("CSV write", best(lambda: write_log(log, out)), base, "np.savetxt"))
        assert out.read_bytes() == ref.read_bytes()
        base = best(lambda: dict(np.load(npz)))
        rows.append(("NPZ", best(lambda: read_log(npz)), base, "np.load"))
        from rosbags.highlevel import AnyReader

        def raw(path):
            with AnyReader([path]) as reader:
                for conn, _, data in reader.messages():
                    reader.deserialize(data, conn.msgtype)

        for storage, path in bags.items():
            rows.append(
                (
                    f"bag {storage}",
                    best(lambda p=path: read_log(p), 1),
                    best(lambda p=path: raw(p), 1),
                    "rosbags deserialize",
                )
            )
        print(f"{K} samples x {len(JOINTS)} joints (60 s at 1 kHz); best of 3 (bags: 1)")
        print(f"{'format':>12} {'dynid [s]':>10} {'baseline [s]':>13} {'ratio':>6}  baseline")
        for name, ours, ref, label in rows:
            print(f"{name:>12} {ours:10.3f} {ref:13.3f} {ours / ref:6.2f}  {label}")
        uniform = best(lambda: prepare_logs(log, JOINTS, min_samples=201))
        resampled = best(lambda: prepare_logs(jitter, JOINTS, min_samples=201))
        print(
            f"prepare_logs, uniform log: {uniform:.3f} s; "
            f"with ±10 % jitter (Akima resampling): {resampled:.3f} s"
        )


if __name__ == "__main__":
    main()
