"""Identification from a log with pushes: accuracy against the push-free log, and the time cost.

The case of the project's "Identify from working logs" issue: a 30 s, 1 kHz simulated UR5
training log (Fourier excitation, seed 7, the simulator's default measurement), the input URDF
13 % wrong (every body perturbed, seed 5), and the same log with three smooth pushes of 1–2 s
(5–12 N·m, on one or two joints each) added to the measured torques, the motion unchanged.
Both are identified with the defaults and validated on a third log of another motion (seed 8).

Printed:

- held-out error (overall and worst joint) from the push-free and from the pushed log, and
  their ratio (goal: ≤ 1.5);
- per push, the share of the time it exceeds a tenth of its peak that lies inside a reported
  span (goal: ≥ 90 %), and the share of the time farther than 0.5 s from any push that is
  reported (goal: ≤ 2 %);
- the time of ``identify_robot`` with the search for external torques against the same call
  with the search replaced by "no spans" (the baseline), best of ``--repeats`` alternating runs
  on each log (goal: ≤ 1.25).

Run: PYTHONPATH=src python benchmarks/identify_contacts.py [--repeats N]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import dynid.workflow.identify as workflow
from dynid import load_robot
from dynid.logs import PreparedLogs
from dynid.model.parametrization import perturb_bodies
from dynid.model.urdf_writer import write_identified_urdf
from dynid.simulation.simulator import default_setpoint, simulate
from dynid.workflow.contacts import Contacts
from dynid.workflow.report import IdentificationReport

#: (start [s], duration [s], joints, peaks [N·m]) of the three pushes.
PUSHES = (
    (4.3, 1.5, (1,), (10.0,)),
    (13.1, 1.1, (0, 2), (6.0, -8.0)),
    (21.7, 1.9, (3, 4), (5.0, 12.0)),
)


def bump(t: np.ndarray, start: float, duration: float, peak: float) -> np.ndarray:
    """A raised-cosine bump: 0 outside [start, start + duration], ``peak`` at its middle."""
    x = np.clip((t - start) / duration, 0.0, 1.0)
    return peak * 0.5 * (1.0 - np.cos(2.0 * np.pi * x))


def _no_search(robot, train: PreparedLogs, terms, spec, method, steps):  # type: ignore[no-untyped-def]
    """The baseline: the identification on every sample, no search for external torques."""
    result = workflow._identify(robot, train, terms, spec, method, steps)
    segments = list(train)
    masks = tuple(np.zeros(s.n_samples, dtype=bool) for s in segments)
    return result, train, Contacts((), masks, tuple(float(s.dt) for s in segments))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    robot = load_robot("ur5")
    log = simulate(robot, default_setpoint(robot, "fourier", 30.0, seed=7), 30.0, seed=7)
    held = simulate(robot, default_setpoint(robot, "fourier", 30.0, seed=8), 30.0, seed=8)
    held = dataclasses.replace(held, source="held")
    ext = np.zeros_like(log.tau)
    for start, duration, joints, peaks in PUSHES:
        for j, peak in zip(joints, peaks, strict=True):
            ext[:, j] += bump(log.t, start, duration, peak)
    logs = {
        "push-free": log,
        "pushed": dataclasses.replace(log, tau=log.tau + ext, source="pushed"),
    }
    with tempfile.TemporaryDirectory() as tmp:
        wrong = Path(tmp) / "wrong.urdf"
        write_identified_urdf(robot.model_path, wrong, robot, perturb_bodies(robot.model, seed=5))
        start = load_robot(str(wrong))
        search = workflow._identify_around_contacts
        times: dict[tuple[str, str], list[float]] = {}
        found: dict[tuple[str, str], IdentificationReport] = {}
        for _ in range(args.repeats):
            for mode, function in (("baseline", _no_search), ("search", search)):
                workflow._identify_around_contacts = function  # type: ignore[assignment]
                for name, tr in logs.items():
                    t0 = time.perf_counter()
                    found[(name, mode)] = workflow.identify_robot(
                        start, [tr], validate=[held], force=True
                    )
                    times.setdefault((name, mode), []).append(time.perf_counter() - t0)
        workflow._identify_around_contacts = search  # type: ignore[assignment]
    reports = {name: found[(name, "search")] for name in logs}
    base = found[("pushed", "baseline")].validation_total
    assert base is not None
    print(
        f"without the search, from the pushed log: held-out {100 * base.relative_rms:.4f} % "
        f"overall, {100 * np.nanmax(base.nrmse):.3f} % worst joint"
    )
    print("held-out error          overall [%]   worst joint [%]   spans")
    for name, rep in reports.items():
        v = rep.validation_total
        assert v is not None
        print(
            f"  from the {name:<10} {100 * v.relative_rms:>12.4f} {100 * np.nanmax(v.nrmse):>17.3f}"
            f"   {len(rep.external_torque)}   filter {rep.result.filter_name}"
        )
    a, b = (reports[n].validation_total for n in logs)
    assert a is not None and b is not None
    print(
        f"  ratio pushed / push-free: overall {b.relative_rms / a.relative_rms:.3f}, worst joint "
        f"{np.nanmax(b.nrmse) / np.nanmax(a.nrmse):.3f} (goal <= 1.5)"
    )
    t = log.t
    reported = np.zeros(t.size, dtype=bool)
    for span in reports["pushed"].external_torque:
        print(f"  {span.line()}")
        reported |= (t >= span.start) & (t <= span.end)
    far = np.ones(t.size, dtype=bool)
    for start_s, duration, joints, peaks in PUSHES:
        above = (np.abs(ext[:, list(joints)]) > 0.1 * np.abs(np.array(peaks))).any(axis=1)
        during = above & (t >= start_s) & (t <= start_s + duration)
        print(
            f"  push at {start_s:g} s: {100 * reported[during].mean():.1f} % of its time above a "
            "tenth of its peak reported (goal >= 90 %)"
        )
        far &= (t < start_s - 0.5) | (t > start_s + duration + 0.5)
    print(
        f"  time farther than 0.5 s from any push reported: {100 * reported[far].mean():.2f} % "
        "(goal <= 2 %)"
    )
    print(f"time of identify_robot, best of {args.repeats} (search / baseline, goal <= 1.25)")
    for name in logs:
        base, with_search = min(times[(name, "baseline")]), min(times[(name, "search")])
        print(f"  {name:<10} {with_search:.3f} s / {base:.3f} s = {with_search / base:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
