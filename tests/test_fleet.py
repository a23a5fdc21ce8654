"""``dynid fleet`` and ``run_fleet`` on a real ``distributed.LocalCluster`` (no mocks).

One small fleet, simulated once per module: arm A identified on three dates (the third after
its friction was raised by half), arm B from a corrupt log. Run with 2 workers and with 1, the
tables must be identical but for the wall times; the corrupt log is an error row and the batch
goes on; a rerun skips what is done; the raised friction is flagged as drift, the unchanged
dates are not. Bad manifests give exit code 2 and one line.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from dynid.cli import main
from dynid.fleet import read_manifest, run_fleet
from dynid.fleet.item import ItemRecord
from dynid.logs import write_log
from dynid.model.robot import load_robot
from dynid.simulation.simulator import default_setpoint, simulate

pytest.importorskip("distributed")

DURATION = 5.0  # [s]
#: (seed, friction scale, date) of arm A's logs: the third after its friction was raised.
ARM_A = ((1, 1.0, "2026-01-01"), (2, 1.0, "2026-02-01"), (3, 1.5, "2026-03-01"))
VISCOUS, COULOMB = 0.8, 1.5  # [N·m·s/rad], [N·m]
# Per-row options that keep the items fast (0.15 s each against 1-6 s with the automatic filter
# and the consistent method); the defaults are exercised by benchmarks/fleet.py.
FILTER = "harris:50:3"
TIMES = ["seconds", "cpu_seconds"]  # the only columns that may differ between runs


@pytest.fixture(scope="module")
def fleet_dir(tmp_path_factory):
    """Logs and a manifest: arm A on three dates, arm B from a corrupt log."""
    root = tmp_path_factory.mktemp("fleet")
    (root / "logs").mkdir()
    rows = ["robot,urdf,log,date,friction,filter,estimator,validate"]
    for k, (seed, scale, date) in enumerate(ARM_A):
        robot = load_robot("ur5")
        robot.model.damping[:] = VISCOUS * scale
        robot.model.friction[:] = COULOMB * scale
        sp = default_setpoint(robot, "fourier", DURATION, seed=seed)
        write_log(simulate(robot, sp, DURATION, seed=seed), root / "logs" / f"a{k}.csv")
        held = "logs/a1.csv" if k == 0 else ""  # one row with a held-out log
        rows.append(f"armA,ur5,logs/a{k}.csv,{date},viscous+coulomb,{FILTER},ols,{held}")
    (root / "logs" / "corrupt.csv").write_text("t,q_shoulder_pan_joint\n0.0,abc\n")
    rows.append("armB,ur5,logs/corrupt.csv,2026-01-15,,,,")
    (root / "manifest.csv").write_text("\n".join(rows) + "\n")
    return root


@pytest.fixture(scope="module")
def two_workers(fleet_dir):
    return run_fleet(fleet_dir / "manifest.csv", fleet_dir / "out2", workers=2)


@pytest.mark.slow
def test_every_item_is_a_row_in_manifest_order_and_the_error_row_does_not_stop_the_batch(
    fleet_dir, two_workers
):
    frame = pd.read_csv(fleet_dir / "out2" / "results.csv")
    assert list(frame["robot"]) == ["armA"] * 3 + ["armB"]
    assert list(frame["date"]) == [d for _, _, d in ARM_A] + ["2026-01-15"]
    assert list(frame["status"]) == ["ok", "ok", "ok", "error"]
    error = frame["error"].iloc[3]
    assert "corrupt.csv" in error and "\n" not in error
    assert list(frame.columns[:8]) == [
        "robot",
        "date",
        "log",
        "status",
        "error",
        "seconds",
        "cpu_seconds",
        "filter",
    ]
    assert "shoulder_pan_joint.fv" in frame.columns and "std:shoulder_pan_joint.fv" in frame.columns
    assert frame.loc[3, "shoulder_pan_joint.fv"] != frame.loc[3, "shoulder_pan_joint.fv"]  # NaN
    parquet = pd.read_parquet(fleet_dir / "out2" / "results.parquet")
    text = ["robot", "date", "log", "status", "error", "filter"]
    frame[text] = frame[text].fillna("")  # CSV reads empty cells as NaN
    pd.testing.assert_frame_equal(parquet, frame, check_dtype=False)
    # Validation figures: on the held-out log where one is given, the self-check everywhere.
    assert 0 < frame.loc[0, "validate_rel_rms"] < 0.05
    assert frame["validate_rel_rms"].iloc[1:].isna().all()
    assert (frame["selfcheck_rel_rms"].iloc[:3] < 0.05).all()
    # The viscous friction identified on the unchanged dates is near the simulated one.
    assert abs(frame.loc[0, "elbow_joint.fv"] - VISCOUS) < 0.2 * VISCOUS
    assert (fleet_dir / "out2" / "drift_armA.png").stat().st_size > 10_000
    assert not list((fleet_dir / "out2").glob(".*"))  # no temporary file left


@pytest.mark.slow
def test_results_do_not_depend_on_the_number_of_workers(fleet_dir, two_workers):
    run_fleet(fleet_dir / "manifest.csv", fleet_dir / "out1", workers=1, plots=False)
    one = pd.read_parquet(fleet_dir / "out1" / "results.parquet").drop(columns=TIMES)
    two = pd.read_parquet(fleet_dir / "out2" / "results.parquet").drop(columns=TIMES)
    pd.testing.assert_frame_equal(one, two, check_exact=True)


@pytest.mark.slow
def test_an_existing_cluster_gives_the_same_results(fleet_dir, two_workers):
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        result = run_fleet(
            fleet_dir / "manifest.csv",
            fleet_dir / "out_scheduler",
            scheduler=cluster.scheduler_address,
            plots=False,
        )
    assert [r.status for r in result.records] == ["ok", "ok", "ok", "error"]
    there = pd.read_parquet(fleet_dir / "out_scheduler" / "results.parquet").drop(columns=TIMES)
    here = pd.read_parquet(fleet_dir / "out2" / "results.parquet").drop(columns=TIMES)
    pd.testing.assert_frame_equal(there, here, check_exact=True)


def test_the_raised_friction_is_flagged_and_the_unchanged_dates_are_not(fleet_dir, two_workers):
    drift = pd.read_csv(fleet_dir / "out2" / "drift.csv")
    assert set(drift["robot"]) == {"armA"}
    same = drift[drift["date_to"] == "2026-02-01"]
    changed = drift[drift["date_to"] == "2026-03-01"]
    assert len(same) > 0 and not same["flagged"].any(), same.sort_values("z").tail()
    flagged = set(changed.loc[changed["flagged"], "parameter"])
    assert {"shoulder_pan_joint.fv", "elbow_joint.fc"} <= flagged, changed
    assert all(changed.loc[changed["flagged"], "change"] > 0)  # friction went up
    summary = two_workers.summary()
    assert "armA" in summary and "armB" in summary and "corrupt.csv" in summary


@pytest.mark.slow
def test_a_rerun_skips_the_items_done_and_redoes_only_a_missing_one(fleet_dir, two_workers, capsys):
    out = fleet_dir / "out2"
    before = (out / "results.csv").read_text()
    # Through the command line: nothing to do, no cluster started.
    t0 = time.perf_counter()
    assert (
        main(["fleet", str(fleet_dir / "manifest.csv"), "--out", str(out), "--workers", "1"]) == 0
    )
    assert time.perf_counter() - t0 < 10
    assert "0 identified now, 4 done before" in capsys.readouterr().out
    assert (out / "results.csv").read_text() == before
    # The corrupt item's record removed: only it is identified again.
    manifest = read_manifest(fleet_dir / "manifest.csv")
    (out / "items" / f"{manifest.items[3].key}.json").unlink()
    again = run_fleet(manifest, out, workers=1)
    assert (again.computed, again.skipped) == (1, 3)
    assert (out / "results.csv").read_text().splitlines()[:4] == before.splitlines()[:4]
    assert ItemRecord.read(out / "items" / f"{manifest.items[0].key}.json").status == "ok"


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("robot,urdf,log\narmA,ur5,logs/a0.csv\n", "column date missing"),
        (
            "robot,urdf,log,date\narmA,ur5,logs/nope.csv,2026-01-01\n",
            "row 2, column log: no such file",
        ),
        (
            "robot,urdf,log,date\narmA,ur5,logs/a0.csv,2026-01-01\narmA,ur5,logs/a1.csv,01/02/26\n",
            "row 3, column date",
        ),
        (
            "robot,urdf,log,date,friction\narmA,ur5,logs/a0.csv,2026-01-01,sticky\n",
            "row 2, column friction",
        ),
        ("robot,urdf,log,date,frction\narmA,ur5,logs/a0.csv,2026-01-01,none\n", "unknown column"),
    ],
)
def test_a_bad_manifest_is_one_line_and_exit_code_2(fleet_dir, tmp_path, capsys, text, expected):
    bad = fleet_dir / f"bad_{abs(hash(text))}.csv"
    bad.write_text(text)
    assert main(["fleet", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("dynid fleet: error: ") and expected in err, err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def _descendants(pid: int) -> list[int]:
    import psutil

    try:
        return [p.pid for p in psutil.Process(pid).children(recursive=True)]
    except psutil.NoSuchProcess:
        return []


def _reader_is_waiting(fifo: Path) -> bool:
    """Whether a process has the named pipe open for reading (a writer's open then succeeds)."""
    try:
        fd = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
    except OSError:  # ENXIO: no reader yet
        return False
    os.close(fd)
    return True


@pytest.mark.slow
def test_ctrl_c_shuts_the_cluster_down_and_leaves_no_worker(fleet_dir, tmp_path):
    import psutil

    # The item's log is a named pipe nobody writes to: its worker blocks reading it, so the
    # fleet is still running when Ctrl-C comes, on a machine of any speed. The test waits on
    # that state (a reader on the pipe), not on a sleep.
    (tmp_path / "logs").mkdir()
    fifo = tmp_path / "logs" / "blocked.csv"
    os.mkfifo(fifo)
    manifest = tmp_path / "manifest.csv"
    manifest.write_text(
        "robot,urdf,log,date,friction,filter,estimator\n"
        f"armA,ur5,logs/blocked.csv,2026-01-01,viscous+coulomb,{FILTER},ols\n"
    )
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1] / "src")}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "dynid",
            "fleet",
            str(manifest),
            "--out",
            str(tmp_path / "out"),
            "--workers",
            "2",
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    writer = None
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if _reader_is_waiting(fifo):
                break
            time.sleep(0.05)
        assert proc.poll() is None, proc.communicate()[1].decode()
        # Hold the pipe open so that the worker's read blocks rather than seeing end of file.
        writer = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
        children = _descendants(proc.pid)
        assert len(children) >= 2, "the workers never started"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
        if writer is not None:
            os.close(writer)
    assert proc.returncode == 130, err.decode()
    assert b"interrupted" in err

    def running(pid: int) -> bool:
        try:
            return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
        except psutil.NoSuchProcess:
            return False

    # The workers are reaped after the parent exits at the latest; wait for that state.
    deadline = time.monotonic() + 30
    alive = children
    while alive and time.monotonic() < deadline:
        alive = [pid for pid in children if running(pid)]
        time.sleep(0.1)
    assert not alive, alive
    assert not (tmp_path / "out" / "results.csv").exists()


def test_a_refused_model_is_a_refused_row_that_keeps_the_estimate(fleet_dir):
    from dataclasses import replace

    import numpy as np

    from dynid.fleet import identify_item
    from dynid.logs import read_log

    log = read_log(fleet_dir / "logs" / "a0.csv")
    # Torques drowned in noise: most of them unexplained, so the self-check refuses the model.
    noise = np.random.default_rng(0).standard_normal(log.tau.shape) * 3 * np.std(log.tau, axis=0)
    write_log(replace(log, tau=log.tau + noise), fleet_dir / "logs" / "noisy.csv")
    path = fleet_dir / "noisy.csv"
    path.write_text(
        f"robot,urdf,log,date,friction,filter,estimator\n"
        f"armF,ur5,logs/noisy.csv,2026-01-01,viscous+coulomb,{FILTER},ols\n"
    )
    record = identify_item(read_manifest(path).items[0])
    assert record.status == "refused", record.error
    assert "not written" in record.error and "\n" not in record.error
    assert record.names and len(record.theta) == len(record.names)
