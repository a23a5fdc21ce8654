"""External torques in a torque residual (dynid.identification.external) and in ``dynid predict``.

Three kinds of checks:

* the algorithm on synthetic residuals (noise through a regressive filter, bumps, steps, a
  joint at rest held by static friction, segments), and its helpers against their definitions;
* issue 23's goals on a simulated 30 s, 1 kHz UR5 log (Fourier excitation) with three smooth
  pushes (raised-cosine bumps of 1–2 s, 5–12 N·m, on one or two joints) added to the measured
  torques, the motion unchanged: >= 90 % of the time each push exceeds a tenth of its peak
  lies inside reported spans, <= 2 % of the time farther than 0.5 s from any push is reported,
  with the residual of the true model and of a model identified from the push-free log; a
  lasting step of 3 N·m is reported as ``lasting``;
* the public UR10e dataset (converted by examples/ur10e_dataset.py; skipped without it): every
  push of the two collision runs is reported by ``dynid predict`` with the model identified
  from the training log, and the logs without contacts have <= 2 % of their time reported.
"""

from __future__ import annotations

import dataclasses
import json
import os
import runpy
from pathlib import Path

import numpy as np
import pytest

from dynid.cli import main
from dynid.dynamics.terms import JointTerms
from dynid.exceptions import InputError
from dynid.filters.regression import RegressionFilter
from dynid.identification.external import (
    DetectionSettings,
    ExternalTorque,
    find_external_torques,
    joint_speeds,
    static_friction,
)
from dynid.logs import write_log
from dynid.model.parametrization import perturb_bodies
from dynid.model.robot import load_robot
from dynid.model.urdf_writer import write_identified_urdf
from dynid.simulation.simulator import default_setpoint, simulate
from dynid.workflow.identify import identify_robot
from dynid.workflow.predict import predict

NAMES = ("j0", "j1", "j2")
DT = 1e-3  # [s]
HALF = 80  # filter half-width [samples]


def bump(t, start, duration, peak):
    """A raised-cosine bump: 0 outside [start, start + duration], ``peak`` at its middle."""
    x = np.clip((t - start) / duration, 0.0, 1.0)
    return peak * 0.5 * (1.0 - np.cos(2.0 * np.pi * x))


def smooth_step(t, start, rise, size):
    """0 before ``start``, ``size`` after ``start + rise``, a half cosine in between."""
    x = np.clip((t - start) / rise, 0.0, 1.0)
    return size * 0.5 * (1.0 - np.cos(np.pi * x))


def filtered_noise(k, n, sigma, seed):
    """White noise through a Harris filter's output 0, scaled to standard deviation ``sigma``."""
    x = np.random.default_rng(seed).normal(0.0, 1.0, (k + 4 * HALF, n))
    y = RegressionFilter(HALF, 4).apply(x, axis=0)[0][2 * HALF : -2 * HALF]
    return sigma * y / y.std(axis=0)


def synthetic(duration=20.0, sigma=0.05, seed=0):
    """Time stamps, one segment, the interior mask and a residual of filtered noise [N·m]."""
    t = np.arange(round(duration / DT)) * DT
    interior = np.ones(t.size, dtype=bool)
    interior[:HALF] = interior[-HALF:] = False
    return t, np.zeros(t.size, dtype=int), interior, filtered_noise(t.size, len(NAMES), sigma, seed)


def detect(t, segment, interior, residual, **options):
    return find_external_torques(
        residual, t, segment, NAMES, "synthetic", half_width=HALF * DT, interior=interior, **options
    )


def covered(detection, t, inside):
    """The share of the samples ``inside`` (mask) that lie within a reported span."""
    reported = np.zeros(t.size, dtype=bool)
    for span in detection.spans:
        reported |= (t >= span.start) & (t <= span.end)
    return float(reported[inside].mean())


# --- the algorithm on synthetic residuals -------------------------------------------------------


@pytest.mark.parametrize("seed", range(4))
def test_filtered_noise_alone_raises_no_span(seed):
    t, segment, interior, r = synthetic(seed=seed)
    found = detect(t, segment, interior, r)
    assert found.spans == () and found.share == 0.0 and not found.mask.any()
    # The scale is the noise's standard deviation (second differences over the half-width).
    assert found.scale == pytest.approx(r[interior].std(axis=0), rel=0.1)


def test_a_bump_is_one_transient_span_covering_it_on_its_joint():
    t, segment, interior, r = synthetic()
    r[:, 1] += bump(t, 8.0, 1.5, 1.0)  # 20 σ of the noise
    found = detect(t, segment, interior, r)
    (span,) = found.spans
    assert span.joints == ("j1",) and span.kind == "transient" and span.log == "synthetic"
    assert span.peak == pytest.approx(1.0, rel=0.1)
    tenth = bump(t, 8.0, 1.5, 1.0) > 0.1
    assert covered(found, t, tenth) >= 0.95
    assert 7.8 < span.start < 8.2 and 9.3 < span.end < 9.7  # widened by the half-width only
    assert found.mask.sum() == round((span.end - span.start) / DT) + 1
    assert found.share == pytest.approx(found.mask.mean())


def test_a_step_that_stays_is_lasting_and_a_push_before_it_transient():
    t, segment, interior, r = synthetic(duration=30.0)
    r[:, 2] += smooth_step(t, 20.0, 0.5, 1.0)
    r[:, 0] += bump(t, 5.0, 1.0, 1.0)
    found = detect(t, segment, interior, r)
    push, step = found.spans
    assert push.kind == "transient" and push.joints == ("j0",)
    assert step.kind == "lasting" and step.joints == ("j2",)
    assert 19.8 < step.start < 20.3 and step.end == pytest.approx(t[-1])


def test_a_load_held_longer_than_a_push_is_lasting_even_if_it_is_released():
    t, segment, interior, r = synthetic(duration=30.0)
    r[:, 1] += smooth_step(t, 8.0, 0.3, 1.0) - smooth_step(t, 14.0, 0.3, 1.0)
    (span,) = detect(t, segment, interior, r).spans
    assert span.kind == "lasting" and 13.9 < span.end < 14.6
    short = DetectionSettings(lasting_seconds=10.0)
    assert detect(t, segment, interior, r, settings=short).spans[0].kind == "transient"


def test_spans_closer_than_the_merge_distance_are_one_and_short_ones_are_dropped():
    t, segment, interior, r = synthetic()
    r[:, 0] += bump(t, 5.0, 0.8, 1.0) + bump(t, 6.05, 0.8, 1.0)  # released for ~0.25 s
    r[:, 1] += bump(t, 12.0, 0.15, 1.0)  # above threshold for well under 0.2 s
    found = detect(t, segment, interior, r)
    (span,) = found.spans
    assert span.start < 5.1 and span.end > 6.8
    apart = detect(t, segment, interior, r, settings=DetectionSettings(merge_seconds=0.0))
    assert len(apart.spans) == 2
    keep_short = detect(t, segment, interior, r, settings=DetectionSettings(min_seconds=0.0))
    assert any(s.joints == ("j1",) for s in keep_short.spans)


def test_spans_never_cross_a_segment_boundary():
    t, segment, interior, r = synthetic()
    segment[t >= 10.0] = 1
    t = np.where(segment == 1, t + 5.0, t)  # a 5 s gap in the log's time
    interior[(t > 9.9) & (t < 15.1)] = False
    r[:, 0] += bump(t, 8.0, 1.0, 1.0) + bump(t, 16.0, 1.0, 1.0)
    found = detect(t, segment, interior, r)
    assert len(found.spans) == 2
    for span in found.spans:
        inside = (t >= span.start) & (t <= span.end)
        assert np.unique(segment[inside]).size == 1
    assert not found.mask[(t > 9.95) & (t < 15.05)].any()


def test_static_friction_explains_a_level_held_at_rest_but_not_a_push_beyond_it():
    t, segment, interior, r = synthetic()
    dq = np.zeros_like(r)  # the arm holds a pose
    friction = np.array([2.0, 2.0, 2.0])  # [N·m]
    r[:, 0] += np.where(t > 14.0, 1.6, 0.0)  # static friction holds 80 % of its level
    r[:, 1] += bump(t, 8.0, 1.0, 5.0)  # a push beyond it
    found = detect(t, segment, interior, r, dq=dq, friction=friction)
    (span,) = found.spans
    assert span.joints == ("j1",) and 7.8 < span.start < 8.3 and 8.7 < span.end < 9.2
    # Without the model's friction the held level is an external torque from t = 14 s on.
    assert detect(t, segment, interior, r, dq=dq).spans[-1].kind == "lasting"
    # In motion, the band does not apply.
    moving = detect(t, segment, interior, r, dq=dq + 1.0, friction=friction)
    assert moving.spans[-1].joints == ("j0",) and moving.spans[-1].kind == "lasting"


def test_to_dict_has_exactly_the_report_keys():
    t, segment, interior, r = synthetic()
    r[:, 2] -= bump(t, 3.0, 1.0, 1.0)
    found = detect(t, segment, interior, r)
    (d,) = found.to_list()
    assert set(d) == {"log", "start", "end", "joints", "kind", "peak"}
    assert d["joints"] == ["j2"] and d["kind"] == "transient" and d["peak"] > 0.9
    assert json.loads(json.dumps(d, allow_nan=False)) == d
    assert found.lines() == [found.spans[0].line()] and "j2" in found.lines()[0]
    assert isinstance(found.spans[0], ExternalTorque)
    with pytest.raises(dataclasses.FrozenInstanceError):
        found.spans[0].peak = 0.0  # type: ignore[misc]


def test_static_friction_is_each_terms_torque_at_breakaway():
    # The torques of the table in dynid.dynamics.terms at a vanishing speed, sign saturated:
    # +: f_c + f_s + f_d + μ_m|τ| (the drive delivers power, τ > 0), −: −f_c − f_s + f_d − μ_b|τ|.
    values = {
        "a": {"viscous": 3.0, "coulomb": 2.0, "stribeck": 0.5, "offset": 1.0},
        "b": {"coulomb": 1.0, "coulomb_dir": 0.3, "load_motoring": 0.1, "load_braking": 0.2},
        "c": {"armature": 0.4},
    }
    terms = JointTerms.from_values(("a", "b", "c"), values)
    load = np.array([[5.0, 10.0, 3.0], [5.0, -10.0, 3.0]])  # [N·m]
    band = static_friction(terms, load)
    assert band[:, 0] == pytest.approx([2.5, 2.5])
    # τ > 0: motoring forwards, braking backwards; τ < 0: the other way round.
    assert band[:, 1] == pytest.approx([max(1.3 + 1.0, 1.0 - 0.3 + 2.0), max(1.3 + 2.0, 0.7 + 1.0)])
    assert band[:, 2] == pytest.approx([0.0, 0.0])
    none = JointTerms.uniform(("a", "b", "c"), ()).with_values(np.zeros(0))
    assert not static_friction(none, load).any()


def test_joint_speeds_are_the_derivative_within_each_segment(sines):
    t, q, dq, _ = sines(2, duration=2.0)
    segment = (t >= 1.0).astype(int)
    v = joint_speeds(q, t, segment)
    assert np.max(np.abs(v - dq)) < 1e-2 * np.max(np.abs(dq))


def test_bad_inputs_are_refused_with_what_to_pass():
    t, segment, _, r = synthetic(duration=2.0)
    with pytest.raises(InputError, match=r"residual of shape \(2000, 2\): need \(K, 3\)"):
        find_external_torques(r[:, :2], t, segment, NAMES, "x")
    with pytest.raises(InputError, match="t, segment and interior must each have 2000 samples"):
        find_external_torques(r, t[:-1], segment, NAMES, "x")
    with pytest.raises(InputError, match=r"dq of shape \(2000, 2\): need \(2000, 3\)"):
        find_external_torques(r, t, segment, NAMES, "x", dq=r[:, :2])
    with pytest.raises(InputError, match="leave <= enter"):
        DetectionSettings(enter=2.0, leave=3.0)
    with pytest.raises(InputError, match="min_seconds must be a finite number"):
        DetectionSettings(min_seconds=float("nan"))


# --- issue 23's goals on a simulated UR5 log ----------------------------------------------------

#: (start [s], duration [s], joints, peaks [N·m]) of the three pushes.
PUSHES = (
    (4.3, 1.5, (1,), (10.0,)),
    (13.1, 1.1, (0, 2), (6.0, -8.0)),
    (21.7, 1.9, (3, 4), (5.0, 12.0)),
)


def external(t, pushes, n):
    out = np.zeros((t.size, n))
    for start, duration, joints, peaks in pushes:
        for j, peak in zip(joints, peaks, strict=True):
            out[:, j] += bump(t, start, duration, peak)
    return out


def push_goals(report, log, ext, pushes):
    """Per push, the covered share of its time above a tenth of its peak; the far share."""
    t = report.prediction.t
    k = np.searchsorted(log.t, t - 1e-9)
    reported = np.zeros(t.size, dtype=bool)
    for span in report.external_torque:
        reported |= (t >= span.start) & (t <= span.end)
    shares = []
    for start, duration, joints, peaks in pushes:
        above = np.abs(ext[k][:, list(joints)]) > 0.1 * np.abs(np.array(peaks))
        during = (t >= start) & (t <= start + duration)
        shares.append(float(reported[above.any(axis=1) & during].mean()))
    far = np.ones(t.size, dtype=bool)
    for start, duration, *_ in pushes:
        far &= (t < start - 0.5) | (t > start + duration + 0.5)
    return shares, float(reported[far].mean())


@pytest.fixture(scope="module")
def ur5_runs(tmp_path_factory):
    """The true UR5, its push-free 30 s log, the log with pushes, and the pushes' torques."""
    robot = load_robot("ur5")
    log = simulate(robot, default_setpoint(robot, "fourier", 30.0, seed=7), 30.0, seed=7)
    ext = external(log.t, PUSHES, robot.model.nv)
    return robot, log, dataclasses.replace(log, tau=log.tau + ext, source="pushed"), ext


@pytest.fixture(scope="module")
def ur5_identified(ur5_runs, tmp_path_factory):
    """The model identified from the push-free log (every joint term, the recorded filter)."""
    robot, log, _, _ = ur5_runs
    out = tmp_path_factory.mktemp("ur5") / "ur5_identified.urdf"
    identify_robot(robot, [log], out=out)
    return load_robot(str(out))


@pytest.mark.slow
@pytest.mark.parametrize("which", ["true", "identified"])
def test_three_simulated_pushes_are_reported_and_nothing_far_from_them(
    which, ur5_runs, ur5_identified
):
    robot, clean, pushed, ext = ur5_runs
    model = robot if which == "true" else ur5_identified
    report = predict(model, pushed)
    shares, far = push_goals(report, pushed, ext, PUSHES)
    assert min(shares) >= 0.9, shares
    assert far <= 0.02
    assert len(report.external_torque) == 3
    assert all(s.kind == "transient" for s in report.external_torque)
    for span, (_, _, joints, peaks) in zip(report.external_torque, PUSHES, strict=True):
        assert set(span.joints) == {robot.joint_names[j] for j in joints}
        assert span.peak == pytest.approx(max(abs(p) for p in peaks), rel=0.1)
    assert not predict(model, clean).external_torque  # the push-free log raises no span


@pytest.mark.slow
def test_a_lasting_step_of_3_nm_is_lasting_and_a_push_transient(ur5_runs):
    robot, clean, _, _ = ur5_runs
    ext = np.zeros_like(clean.tau)
    ext[:, 2] = smooth_step(clean.t, 18.0, 0.5, 3.0)  # a 3 N·m load from t = 18 s on
    ext[:, 0] = bump(clean.t, 6.0, 1.5, 8.0)
    report = predict(robot, dataclasses.replace(clean, tau=clean.tau + ext))
    push, step = report.external_torque
    assert push.kind == "transient" and push.joints == ("shoulder_pan_joint",)
    assert step.kind == "lasting" and step.joints == ("elbow_joint",)
    assert 17.7 < step.start < 18.4 and step.end == pytest.approx(report.prediction.t[-1])
    assert 3.0 <= step.peak < 4.0  # the step and the noise on it


# --- identify_robot on the log with pushes (issue 23: exclusion, reporting, refusal) -----------


@pytest.fixture(scope="module")
def push_identifications(ur5_runs, tmp_path_factory):
    """The UR5 identified from a URDF 13 % wrong, on the push-free log and on the pushed one.

    Both are validated on a third log, of another motion, without pushes.
    """
    robot, clean, pushed, _ = ur5_runs
    root = tmp_path_factory.mktemp("pushes")
    wrong = root / "wrong.urdf"
    write_identified_urdf(robot.model_path, wrong, robot, perturb_bodies(robot.model, seed=5))
    sp = default_setpoint(robot, "fourier", 30.0, seed=8)
    held = dataclasses.replace(simulate(robot, sp, 30.0, seed=8), source="held")
    reports = {}
    for name, log in (("clean", clean), ("pushed", pushed)):
        reports[name] = identify_robot(
            str(wrong),
            [log],
            validate=[held],
            report=root / f"{name}.json",
            plots=root / f"{name}_plots",
        )
    return root, reports


@pytest.mark.slow
def test_identify_leaves_the_pushes_out_and_predicts_as_without_them(
    ur5_runs, push_identifications
):
    robot, _, pushed, ext = ur5_runs
    _, reports = push_identifications
    clean, push = reports["clean"], reports["pushed"]
    # Issue 23's goal: held-out error within 1.5x of the push-free log's, overall and worst joint.
    assert push.validation_total.relative_rms <= 1.5 * clean.validation_total.relative_rms
    assert np.nanmax(push.validation_total.nrmse) <= 1.5 * np.nanmax(clean.validation_total.nrmse)
    assert push.self_check.passed and clean.self_check.passed
    assert not clean.external_torque  # nothing in the push-free training and held-out logs
    spans = push.external_torque
    assert [s.log for s in spans] == ["pushed"] * 3
    for span, (start, duration, joints, peaks) in zip(spans, PUSHES, strict=True):
        assert set(span.joints) == {robot.joint_names[j] for j in joints}
        assert span.kind == "transient"
        assert span.peak == pytest.approx(max(abs(p) for p in peaks), rel=0.1)
        # The time the push exceeds a tenth of its peak is inside the span; nothing 0.5 s beyond.
        t = pushed.t
        above = (np.abs(ext[:, list(joints)]) > 0.1 * np.abs(np.array(peaks))).any(axis=1)
        assert span.start <= t[above & (t < start + duration)].min()
        assert span.end >= t[above & (t < start + duration)].max()
        assert start - 0.5 <= span.start and span.end <= start + duration + 0.5
    # The fit used the time between the spans only.
    covered = sum(s.end - s.start for s in spans)
    assert push.samples_used <= 1.0 - covered / 30.0 + 0.01


@pytest.mark.slow
def test_the_report_lists_the_spans_in_its_json_and_terminal_table(push_identifications):
    root, reports = push_identifications
    data = json.loads((root / "pushed.json").read_text())
    spans = data["data_quality"]["external_torque"]
    assert [set(s) for s in spans] == [{"log", "start", "end", "joints", "kind", "peak"}] * 3
    assert data["data_quality"]["external_torque_share"]["pushed"] > 0.1
    assert json.loads((root / "clean.json").read_text())["data_quality"]["external_torque"] == []
    table = reports["pushed"].table()
    lines = [line for line in table.splitlines() if ": external torque " in line]
    assert len(lines) == 3 and all("left out of the fit" in line for line in lines)
    assert "external torque: none found in the 2 logs" in reports["clean"].table()
    assert (root / "pushed_plots" / "torque_fit.png").stat().st_size > 0


@pytest.mark.slow
def test_a_load_kept_from_two_thirds_of_the_log_on_is_lasting_and_left_out(ur5_runs):
    robot, clean, _, _ = ur5_runs
    ext = np.zeros_like(clean.tau)
    ext[:, 2] = smooth_step(clean.t, 20.0, 0.5, 3.0)  # 3 N·m on the elbow from t = 20 s on
    report = identify_robot(robot, [dataclasses.replace(clean, tau=clean.tau + ext)])
    (span,) = report.external_torque
    assert span.kind == "lasting" and span.joints == ("elbow_joint",)
    assert 19.4 < span.start < 20.2 and span.end == pytest.approx(clean.t[-1], abs=0.01)
    assert report.samples_used < 0.7  # the fit used the time before it only


def test_a_log_that_is_mostly_contact_is_refused_and_nothing_is_written(tmp_path, capsys):
    robot = load_robot("ur5")
    log = simulate(robot, default_setpoint(robot, "fourier", 20.0, seed=3), 20.0, seed=3)
    ext = np.zeros_like(log.tau)
    for k, start in enumerate(np.arange(0.5, 19.0, 2.0)):  # a 1.8 s push every 2 s
        ext[:, k % 5] += bump(log.t, start, 1.8, 8.0 if k % 2 else -8.0)
    path = tmp_path / "pushed.csv"
    write_log(dataclasses.replace(log, tau=log.tau + ext), path)
    out, report = tmp_path / "id.urdf", tmp_path / "r.json"
    argv = ["identify", "--urdf", "ur5", str(path), "--out", str(out), "--report", str(report)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and str(path) in err
    assert "external torque" in err and "over half" in err
    assert not out.exists() and not report.exists()


# --- the public UR10e dataset ------------------------------------------------------------------

ROOT = Path(__file__).resolve().parents[1]


def _checkout() -> Path | None:
    env = os.environ.get("DYNID_UR10E_DATA")
    path = Path(env) if env else Path("/work/data/dynamic_calibration")
    return path if (path / "dataset_ur10e").is_dir() else None


needs_ur10e = pytest.mark.skipif(
    _checkout() is None,
    reason="UR10e dataset not available: set DYNID_UR10E_DATA to a checkout of "
    "github.com/shamilmamedov/dynamic_calibration",
)
TRAINING = "ur-20_02_12-50sec_12harm"
#: The pushes of the collision runs, seen in the residual of the identified model: the time of
#: each push's peak [s] and the joints where it shows most (a person pushes the arm at a held
#: pose, 0.5–1.5 s each; N·m at the peak).
PUSH_RUNS = {
    "ur-20_01_22-push_pose_1": (
        (2.4, "shoulder_pan_joint"),  # -23
        (5.2, "shoulder_lift_joint"),  # +58, and every joint but the last wrist
        (9.0, "shoulder_lift_joint"),  # +55, pan -25
        (12.5, "shoulder_lift_joint"),  # +73
    ),
    "ur-20_01_22-push_pose_2": (
        (1.0, "shoulder_pan_joint"),  # -35
        (3.2, "shoulder_lift_joint"),  # +73, and every joint but the last wrist
        (5.4, "shoulder_lift_joint"),  # +73
        (8.7, "shoulder_pan_joint"),  # -33, lift +18
        (11.9, "shoulder_lift_joint"),  # +73, and every joint but the last wrist
        (14.7, "shoulder_pan_joint"),  # +51
    ),
}
#: Logs without contacts: the training log and the held-out ones (validation runs p1–p10 and
#: the point-to-point and 15-harmonic runs).
NO_CONTACT = (
    TRAINING,
    "ur-20_01_17-ptp_10_points",
    "ur-20_02_19_15harm50sec",
    *(f"ur-20_01_17-p{i}" for i in range(1, 11)),
)


@pytest.fixture(scope="module")
def ur10e_logs(tmp_path_factory):
    """The runs used here, converted by examples/ur10e_dataset.py (the converter's defaults)."""
    out = tmp_path_factory.mktemp("ur10e_logs")
    example = runpy.run_path(str(ROOT / "examples" / "ur10e_dataset.py"))
    example["convert"](_checkout(), out, only=(*NO_CONTACT, *PUSH_RUNS))
    return out


@pytest.fixture(scope="module")
def ur10e_model(ur10e_logs, tmp_path_factory):
    out = tmp_path_factory.mktemp("ur10e") / "ur10e_identified.urdf"
    identify_robot(str(ur10e_logs / "ur10e.urdf"), [str(ur10e_logs / f"{TRAINING}.csv")], out=out)
    return out


@needs_ur10e
@pytest.mark.slow
@pytest.mark.parametrize("run", sorted(PUSH_RUNS))
def test_every_push_of_the_ur10e_collision_runs_is_reported(run, ur10e_logs, ur10e_model, tmp_path):
    report = predict(ur10e_model, ur10e_logs / f"{run}.csv", out=tmp_path / "pred.csv")
    spans = report.external_torque
    assert len(spans) == len(PUSH_RUNS[run])
    for peak, joint in PUSH_RUNS[run]:
        (span,) = [s for s in spans if s.start <= peak <= s.end]
        assert joint in span.joints and span.kind == "transient"
    columns = (tmp_path / "pred.csv").read_text().split("\n", 1)[0].split(",")
    assert columns[:4] == ["t", "segment", "edge", "external"]


@needs_ur10e
@pytest.mark.slow
def test_ur10e_logs_without_contacts_have_at_most_2_percent_reported(ur10e_logs, ur10e_model):
    shares = {run: predict(ur10e_model, ur10e_logs / f"{run}.csv") for run in NO_CONTACT}
    for run, report in shares.items():
        t = report.prediction.t
        reported = sum(s.end - s.start for s in report.external_torque)
        assert reported <= 0.02 * (t[-1] - t[0]), (run, report.external_torque)


@needs_ur10e
@pytest.mark.slow
def test_dynid_predict_on_a_push_run_reports_the_spans_in_its_json(
    ur10e_logs, ur10e_model, tmp_path, capsys
):
    run = "ur-20_01_22-push_pose_2"
    code = main(
        [
            "predict",
            "--model",
            str(ur10e_model),
            str(ur10e_logs / f"{run}.csv"),
            "--out",
            str(tmp_path / "pred.csv"),
            "--report",
            str(tmp_path / "pred.json"),
        ]
    )
    assert code == 0
    data = json.loads((tmp_path / "pred.json").read_text())
    spans = data["data_quality"]["external_torque"]
    assert len(spans) == len(PUSH_RUNS[run]) and data["data_quality"]["logs"]
    assert all(set(s) == {"log", "start", "end", "joints", "kind", "peak"} for s in spans)
    assert all(s["log"].endswith(f"{run}.csv") and s["peak"] > 20 for s in spans)
    out = capsys.readouterr().out
    assert out.count("external torque ") == len(spans)
