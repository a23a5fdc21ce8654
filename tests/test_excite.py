"""Excitation design: passband, Fourier basis, constraints, objective, CSV, CLI, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import dynid.excite as ex
from dynid import load_robot, read_log
from dynid.cli import main
from dynid.dynamics import inverse_dynamics
from dynid.exceptions import ConstraintError, InputError
from dynid.filters import RegressionFilter, SavitzkyGolay
from dynid.identify.regressor import joint_torque_regressor
from dynid.setpoints import TrajectorySetpoint
from dynid.simulate import simulate


@pytest.fixture(scope="module")
def arm4():
    return load_robot("arm4")


@pytest.fixture(scope="module")
def small_design(arm4):
    """A quick design on arm4: 3 harmonics of 0.1 Hz over 10 s, one short start."""
    return ex.design_excitation(
        arm4, 10.0, harmonics=3, starts=1, screen=8, max_iterations=40, baseline=8, seed=1
    )


def _problem(
    robot, harmonics=3, frequency=0.1, rest=True, armature=False, friction="none", **limits
):
    options = dict(
        margin=0.1, span=None, center=None, position_limits=None, velocity_limit=None,
        acceleration_limit=None, torque_limit=None, velocity_fraction=1.0, torque_fraction=0.8,
    )  # fmt: skip
    options.update(limits)
    lim = ex._limits(robot, **options)
    basis = ex._Basis(harmonics, 2 * np.pi * frequency, rest)
    base = ex._base(robot, armature, friction)
    return ex._Problem(
        robot, basis, lim, base, armature=armature, friction=friction, criterion="cond",
        objective_points=36, grid_points=12, min_motion=0.2,
    )  # fmt: skip


# -- passband --------------------------------------------------------------------------------


def test_passband_edge_is_the_first_crossing_of_the_tolerance():
    f = RegressionFilter(80, 4, window="harris", dt=1e-3)
    edge = ex.passband_edge(f, 0.01)
    w = np.linspace(1e-3, edge, 2000)
    g = f.frequency_response(w)
    err = np.max(
        [np.abs(g[i] - (1j * w) ** i) / w**i for i in range(3)], axis=0
    )  # eq. (18) against the ideal differentiators
    assert err.max() <= 0.01
    w_above = np.array([edge * 1.001])
    g_above = f.frequency_response(w_above)[:, 0]
    assert max(abs(g_above[i] - (1j * w_above[0]) ** i) / w_above[0] ** i for i in range(3)) > 0.01
    # A wider window has a narrower accurate passband.
    assert ex.passband_edge(RegressionFilter(160, 4, dt=1e-3)) < edge


def test_passband_of_an_estimator_without_formula_is_read_off_a_sinusoid():
    # scipy's Savitzky-Golay filter is the rectangular-window regressive filter (eq. (21)).
    sg = SavitzkyGolay(50, 4, 1e-3)
    rect = RegressionFilter(50, 4, window="rectangular", dt=1e-3)
    assert not hasattr(sg, "frequency_response")
    assert ex.passband_edge(sg) == pytest.approx(ex.passband_edge(rect), rel=1e-6)


def test_passband_needs_second_derivatives():
    with pytest.raises(InputError, match="order 2"):
        ex.passband_edge(RegressionFilter(20, 1, dt=1e-3))


# -- Fourier basis and grid bound -------------------------------------------------------------


@pytest.mark.parametrize("rest", [True, False])
def test_basis_is_periodic_with_analytic_derivatives(rest):
    basis = ex._Basis(5, 2 * np.pi * 0.2, rest)
    rng = np.random.default_rng(0)
    x = rng.standard_normal((2, basis.m))
    sp = basis.setpoint(x, np.array([0.3, -0.2]), np.array([1.0, 0.5]), ("a", "b"))
    period = 5.0
    t = np.array([0.0, period, 2 * period])
    np.testing.assert_allclose(sp.position(t)[1:], sp.position(t)[:1].repeat(2, 0), atol=1e-12)
    if rest:
        np.testing.assert_allclose(sp.velocity(t), 0.0, atol=1e-12)
        np.testing.assert_allclose(sp.acceleration(t), 0.0, atol=1e-12)
    else:
        assert np.abs(sp.velocity(t[:1])).max() > 1e-3
    # Basis matrices give the same samples as the set-point.
    tt = np.linspace(0, period, 37)
    p0, p1, p2 = basis.matrices(tt)
    half = np.array([1.0, 0.5])
    np.testing.assert_allclose(np.array([0.3, -0.2]) + (p0 @ x.T) * half, sp.position(tt))
    np.testing.assert_allclose((p1 @ x.T) * half, sp.velocity(tt), atol=1e-12)
    np.testing.assert_allclose((p2 @ x.T) * half, sp.acceleration(tt), atol=1e-12)
    h = 1e-5
    fd = (sp.position(tt + h) - sp.position(tt - h)) / (2 * h)
    np.testing.assert_allclose(fd, sp.velocity(tt), atol=1e-8)


def test_grid_bound_holds_between_samples():
    # Bernstein: a degree-H trigonometric polynomial exceeds its grid maximum by at most the
    # factor 1 / (1 - (ω_H δ)² / 8) between samples.
    rng = np.random.default_rng(3)
    h, points = 5, 12
    basis = ex._Basis(h, 1.0, False)
    grid = ex._grid(2 * np.pi, points * h)
    dense = np.linspace(0, 2 * np.pi, 20001)
    rho = 1 - (h * (2 * np.pi / (points * h))) ** 2 / 8
    x = rng.standard_normal((basis.m, 300)) * rng.uniform(0, 1, (basis.m, 300))
    on_grid = np.abs(basis.matrices(grid)[0] @ x).max(0)
    between = np.abs(basis.matrices(dense)[0] @ x).max(0)
    assert np.all(between <= on_grid / rho * (1 + 1e-12))
    # ... and the bound is nearly attained (a pure top harmonic peaking between two samples).
    assert np.max(between / on_grid) > 1.0


# -- derivatives of the objective and the torque constraints -----------------------------------


def test_torque_jacobian_matches_finite_differences():
    robot = load_robot("arm4")
    model = robot.model
    # Friction and armature exercise the terms added to Pinocchio's RNEA derivatives.
    model.armature[:] = [0.1, 0.2, 0.05, 0.01]
    model.damping[:] = [2.0, 1.0, 0.5, 0.1]
    model.friction[:] = [1.0, 0.5, 0.2, 0.1]
    try:
        prob = _problem(robot)
        z = prob.random_start(np.random.default_rng(4))
        tau, _ = prob._torque_terms(z)
        q, dq, ddq = prob.states(z, prob.torque_grid)
        ref = inverse_dynamics(model, robot.data, q, dq, ddq) / prob.limits.torque
        np.testing.assert_allclose(tau, ref, rtol=1e-10, atol=1e-12)
        jac = prob.torque_jac(z)
        h = 1e-6
        num = np.array(
            [(prob.torque(z + h * e) - prob.torque(z - h * e)) / (2 * h) for e in np.eye(z.size)]
        ).T
        np.testing.assert_allclose(jac, num, atol=1e-6 * np.abs(jac).max())
    finally:
        model.armature[:] = 0.0
        model.damping[:] = 0.0
        model.friction[:] = 0.0


@pytest.mark.parametrize("criterion", ["cond", "logdet"])
@pytest.mark.parametrize(
    ("armature", "friction", "rest"),
    [(False, "none", True), (True, "viscous+coulomb", True), (False, "viscous", False)],
)
def test_objective_gradient_matches_central_differences(arm4, criterion, armature, friction, rest):
    # The exact gradient: eigen-decomposition and regressor derivatives along q, q̇, q̈, with the
    # armature (linear in q̈) and friction (viscous: linear, Coulomb: tanh in q̇) columns too.
    prob = _problem(arm4, armature=armature, friction=friction, rest=rest)
    prob.criterion = criterion
    z = prob.random_start(np.random.default_rng(5))
    g = prob.gradient(z)
    h = 1e-5
    num = np.array(
        [
            (prob._values((z + h * e)[None])[0] - prob._values((z - h * e)[None])[0]) / (2 * h)
            for e in np.eye(z.size)
        ]
    )
    np.testing.assert_allclose(g, num, atol=2e-4 * np.abs(num).max())


def test_motion_jacobian_matches_finite_differences(arm4):
    prob = _problem(arm4)
    z = prob.random_start(np.random.default_rng(6))
    h = 1e-6
    num = np.array(
        [(prob.motion(z + h * e) - prob.motion(z - h * e)) / (2 * h) for e in np.eye(z.size)]
    ).T
    np.testing.assert_allclose(prob.motion_jac(z), num, atol=1e-7)


def test_criteria_against_numpy(arm4):
    prob = _problem(arm4)
    z = prob.random_start(np.random.default_rng(7))
    q, dq, ddq = prob.states(z, prob.obj)
    y = prob.base.columns(joint_torque_regressor(arm4.model, arm4.data, q, dq, ddq))
    flat = y.reshape(-1, prob.base.rank)
    cond = np.linalg.cond(flat / np.linalg.norm(flat, axis=0))
    assert np.exp(prob._values(z[None], "exact")[0]) == pytest.approx(cond, rel=1e-8)
    # The optimiser's smooth condition number: an upper bound within (log r)/p of log cond.
    soft = prob._values(z[None], "cond")[0]
    assert np.log(cond) <= soft <= np.log(cond) + np.log(prob.base.rank) / ex.SOFT_POWER
    prob.set_power(1e4)
    assert prob._values(z[None], "cond")[0] == pytest.approx(np.log(cond), abs=1e-3)
    assert ex.condition_number(arm4, q, dq, ddq) == pytest.approx(cond, rel=1e-8)
    weighted = (y * prob.weight[:, None]).reshape(-1, prob.base.rank)
    _, logdet = np.linalg.slogdet(weighted.T @ weighted / q.shape[0])
    assert prob._values(z[None], "logdet")[0] == pytest.approx(-logdet / prob.base.rank)


def test_random_starts_are_feasible(arm4):
    prob = _problem(arm4)
    for s in range(5):
        z = prob.random_start(np.random.default_rng([0, s]))
        assert prob.violation(z) == 0.0


# -- the design ------------------------------------------------------------------------------


def test_design_meets_every_limit_on_a_dense_grid(arm4, small_design):
    res = small_design
    assert res.period == pytest.approx(10.0) and res.harmonics == 3
    t, q, dq, ddq = res.sample(1e-3)
    assert t[-1] == pytest.approx(10.0)
    margin = ex.DEFAULT_MARGIN
    assert np.all(q >= arm4.lower + margin - 1e-9) and np.all(q <= arm4.upper - margin + 1e-9)
    assert np.all(q.max(0) - q.min(0) <= ex.DEFAULT_SPAN + 1e-9)
    assert np.all(np.abs(dq) <= arm4.velocity_limit + 1e-9)
    tau = inverse_dynamics(arm4.model, arm4.data, q, dq, ddq)
    assert np.all(np.abs(tau) <= 0.8 * arm4.effort_limit + 1e-9)
    # Starts and ends at rest, at the same position.
    np.testing.assert_allclose(dq[[0, -1]], 0.0, atol=1e-12)
    np.testing.assert_allclose(ddq[[0, -1]], 0.0, atol=1e-12)
    np.testing.assert_allclose(q[0], q[-1], atol=1e-12)
    # Every joint moves: RMS motion >= 0.2 × half its span (a motion floor, not a still joint).
    rms = np.sqrt(((q - q.mean(0)) ** 2).mean(0))
    assert np.all(rms >= ex.DEFAULT_MIN_MOTION * ex.DEFAULT_SPAN / 2 * (1 - 1e-3))
    assert max(float(np.max(v)) for v in res.usage.values()) <= 1.0 + 1e-9


def test_design_beats_random_trajectories_with_the_same_spans(arm4, small_design):
    res = small_design
    g = np.linspace(0, res.period, 400, endpoint=False)
    sp = res.setpoint
    cond = ex.condition_number(arm4, sp.position(g), sp.velocity(g), sp.acceleration(g))
    assert res.condition_number == pytest.approx(cond, rel=1e-9)
    randoms = ex.random_fourier(sp, res.span, res.center, count=8, seed=1, points=400)
    conds = [
        ex.condition_number(arm4, r.position(g), r.velocity(g), r.acceleration(g)) for r in randoms
    ]
    np.testing.assert_allclose(np.sort(conds), np.sort(res.baseline_condition_numbers))
    assert res.improvement > 2.0
    assert res.baseline_median == pytest.approx(np.median(conds))


@pytest.fixture(scope="module", params=["arm4", "ur5"])
def default_design(request):
    """``dynid excite``'s defaults (20 s, 6 harmonics of 0.1 Hz, seed 0) on arm4 and UR5."""
    robot = load_robot(request.param)
    return robot, ex.design_excitation(robot, 20.0, seed=0)


def test_default_design_is_five_times_better_conditioned_than_random(default_design):
    """The issue's goal: condition number at least 5x below the random median.

    The median is over 500 random Fourier trajectories with the same harmonics and the design's
    spans and centres; measured (1000 of them) 6.3-6.9x on arm4 (seeds 0-2) and 5.3x on UR5 for
    seed 0 (4.35-5.7x over seeds 0-4, README).
    """
    _, res = default_design
    assert res.harmonics == ex.DEFAULT_HARMONICS and res.baseline_condition_numbers.size == 500
    assert all(s.feasible for s in res.starts)
    assert res.improvement >= 5.0, res.summary()


def test_default_design_identifies_better_than_random(default_design):
    """The issue's second goal: lower parameter errors from a simulated run of the design.

    16-bit A/D, 1 LSB of noise on the positions and σ = 0.5 N·m on the torques, stiff PD
    tracking; OLS on the base parameters with one fixed filter; error ‖Y_s(β̂ − β)‖/‖Y_s β‖ on
    the structural regressor's random motions. The design must beat the median of three random
    trajectories; measured 0.051 % vs 0.10-0.17 % (arm4), 0.14 % vs 0.36-0.45 % (UR5).
    """
    from dynid.identify.base import structural_regressor
    from dynid.identify.engine import identify
    from dynid.measurement import Measurement
    from dynid.parametrization import StandardInertial

    robot, res = default_design
    pi_true = StandardInertial(robot).from_model(robot.model)
    ys = structural_regressor(robot.model, seed=3)
    randoms = ex.random_fourier(res.setpoint, res.span, res.center, count=3, seed=1)
    errors = []
    for sp in [res.setpoint, *randoms]:
        log = simulate(
            robot, sp, 20.0, seed=0, natural_frequency=25.0, gravity_feedforward=True,
            measurement=Measurement(torque_noise=0.5),
        )  # fmt: skip
        fit = identify(robot, log, estimator="harris:200:4", method="ols")
        errors.append(fit.extra["base"].torque_error(ys, fit.beta, pi_true))
    assert errors[0] < np.median(errors[1:]), errors


def test_cli_default_harmonics_is_the_library_default():
    from dynid.commands import excite as command

    assert command.DEFAULT_HARMONICS == ex.DEFAULT_HARMONICS


def test_random_fourier_has_the_requested_spans_and_centres(arm4, small_design):
    span = np.array([0.5, 1.0, 1.5, 2.0])
    center = np.array([0.1, -0.2, 0.3, 0.0])
    for r in ex.random_fourier(small_design.setpoint, span, center, count=4, seed=2):
        q = r.position(np.linspace(0, 10, 400, endpoint=False))
        np.testing.assert_allclose(q.max(0) - q.min(0), span, rtol=1e-12)
        np.testing.assert_allclose(0.5 * (q.max(0) + q.min(0)), center, atol=1e-12)
        np.testing.assert_allclose(r.velocity(np.array([0.0])), 0.0, atol=1e-12)
        assert r.harmonics == 3 and r.base_frequency == small_design.setpoint.base_frequency


def test_logdet_design_and_fixed_centre(arm4):
    res = ex.design_excitation(
        arm4, 10.0, harmonics=3, starts=1, screen=4, max_iterations=15, baseline=3,
        criterion="logdet", center={"joint2": 0.5}, span={"joint2": 1.0},
    )  # fmt: skip
    q = res.sample(1e-2)[1]
    assert q[:, 1].min() >= 0.0 - 1e-9 and q[:, 1].max() <= 1.0 + 1e-9
    assert res.criterion == "logdet" and np.isfinite(res.log_det) and res.log_det <= 0


def test_design_for_a_model_with_friction_and_a_moving_start(arm4):
    res = ex.design_excitation(
        arm4, 10.0, harmonics=3, starts=1, screen=4, max_iterations=20, baseline=3,
        armature=True, friction="viscous+coulomb", rest=False,
    )  # fmt: skip
    assert all(s.feasible for s in res.starts) and not res.rest
    _, q, dq, ddq = res.sample(1e-3)
    # Periodic: the end state is the start state, which moves.
    np.testing.assert_allclose([q[-1], dq[-1], ddq[-1]], [q[0], dq[0], ddq[0]], atol=1e-9)
    assert np.abs(dq[0]).max() > 1e-3
    assert np.all(np.abs(dq) <= arm4.velocity_limit + 1e-9)
    # Friction and armature add 4 + 4 + 4 columns to the 22 rigid-body base parameters; the
    # armatures of joints 1 and 2 merge into the base parameters led by link1.Izz and link2's.
    names = res.base_names
    assert len(names) == 32 and {"joint3.armature", "joint4.fv", "joint4.fc"} <= set(names)
    assert "joint1.armature" not in names
    assert np.isfinite(res.condition_number)


# -- output file -----------------------------------------------------------------------------


def test_csv_is_read_by_simulate_and_by_read_log(tmp_path, arm4, small_design):
    path = ex.write_trajectory(small_design, tmp_path / "traj.csv", arm4, dt=0.01)
    header = path.read_text().splitlines()[0].split(",")
    joints = list(arm4.joint_names)
    assert header == ["t"] + [f"{p}{j}" for p in ("q_", "dq_", "ddq_", "tau_") for j in joints]
    sp = small_design.setpoint
    traj = TrajectorySetpoint.from_csv(path, arm4.joint_names)
    assert traj.duration == pytest.approx(10.0) and traj.describe()["interpolation"] == "quintic"
    # Quintic Hermite through exact q, q̇, q̈: between samples it matches the series closely.
    t = np.linspace(0, 10, 1237)
    np.testing.assert_allclose(traj.position(t), sp.position(t), atol=1e-8)
    log = read_log(path)  # also a dynid log, for dynid view / plot
    np.testing.assert_allclose(log.q, sp.position(log.t), atol=1e-10)
    np.testing.assert_allclose(
        log.tau, inverse_dynamics(arm4.model, arm4.data, log.q, log.dq, log.ddq), rtol=1e-9,
        atol=1e-8,
    )  # fmt: skip
    run = simulate(arm4, traj, 1.0, natural_frequency=25, gravity_feedforward=True)
    assert run.n_samples == 1001


def test_cli_writes_the_trajectory(tmp_path, capsys):
    out = tmp_path / "traj.csv"
    code = main(
        ["excite", "--urdf", "arm4", "--duration", "10", "--harmonics", "3", "--starts", "1",
         "--iterations", "10", "--baseline", "3", "--out", str(out), "--json",
         str(tmp_path / "fig.json"), "--margin", "0.2", "--margin", "joint4=0.3"]
    )  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "condition number" in captured.out and f"wrote {out}" in captured.out
    assert "10001 samples x 4 joints" in captured.out
    log = read_log(out)
    assert np.all(log.q[:, 3] <= 2.6 - 0.3 + 1e-9) and np.all(log.q[:, 0] <= np.pi - 0.2 + 1e-9)
    assert (tmp_path / "fig.json").is_file()


# -- bad input -------------------------------------------------------------------------------


def _cli_error(capsys, tmp_path, *argv):
    out = tmp_path / "traj.csv"
    code = main(["excite", "--out", str(out), "--starts", "1", "--iterations", "5", *argv])
    err = capsys.readouterr().err
    assert code == 2
    assert not out.exists()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dynid excite: error: ")
    return lines[0]


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["--span", "joint2=6"], "span 6 rad of joint joint2 is wider than its range"),
        (["--margin", "joint3=3"], "margin 3 rad of joint joint3 leaves no room"),
        (["--margin", "joint3=3"], "or keep the joint still with --lock joint3=0"),
        (["--duration", "5", "--base-frequency", "0.1"], "duration 5 s is too short"),
        (["--duration", "10", "--base-frequency", "0.15"], "does not divide the duration"),
        (["--duration", "1", "--bandwidth", "2"], "duration 1 s is too short for 6 harmonics"),
        (["--bandwidth", "10"], "beyond the accurate passband"),
        (["--margin", "elbow=0.1"], "unknown joint 'elbow'"),
        (["--velocity-limit", "wrist=1"], "unknown joint 'wrist'"),
        (["--harmonics", "1"], "at least 2 harmonics"),
        (["--filter", "harris:80:1"], "order 2"),
        (["--center", "joint1=4"], "centre 4 rad of joint joint1 is outside its range"),
        (["--torque-fraction", "0.01"], "gravity alone needs"),
    ],
)
def test_bad_input_is_one_line_naming_the_constraint(capsys, tmp_path, argv, expected):
    assert expected in _cli_error(capsys, tmp_path, *argv)


def test_robot_without_limits(capsys, tmp_path, arm4):
    text = arm4.urdf_path.read_text()
    import re

    nolimits = re.sub(r'<limit[^>]*/>', '<limit effort="0" velocity="0" lower="0" upper="0"/>',
                      text)  # fmt: skip
    urdf = tmp_path / "nolimits.urdf"
    urdf.write_text(nolimits)
    line = _cli_error(capsys, tmp_path, "--urdf", str(urdf))
    assert "joint joint1 has no position limits" in line and "--position-limit" in line
    line = _cli_error(
        capsys, tmp_path, "--urdf", str(urdf), "--position-limit", "joint1=-1,1",
        "--position-limit", "joint2=-1,1", "--position-limit", "joint3=-1,1",
        "--position-limit", "joint4=-1,1",
    )  # fmt: skip
    assert "joint joint1 has no velocity limit" in line
    line = _cli_error(
        capsys, tmp_path, "--urdf", str(urdf), "--position-limit", "joint1=-1,1",
        "--position-limit", "joint2=-1,1", "--position-limit", "joint3=-1,1",
        "--position-limit", "joint4=-1,1", "--velocity-limit", "2",
    )  # fmt: skip
    assert "joint joint1 has no effort limit" in line


def test_output_must_be_csv_and_not_the_urdf(capsys, tmp_path, arm4):
    code = main(["excite", "--out", str(tmp_path / "traj.npz")])
    assert code == 2 and "use a .csv file" in capsys.readouterr().err
    urdf = tmp_path / "arm4.urdf"
    urdf.write_text(arm4.urdf_path.read_text())
    before = urdf.read_bytes()
    code = main(["excite", "--urdf", str(urdf), "--out", str(urdf)])
    assert code == 2 and "would overwrite the input" in capsys.readouterr().err
    assert urdf.read_bytes() == before


def test_library_errors_name_the_joint(arm4):
    with pytest.raises(ConstraintError) as info:
        ex.design_excitation(arm4, 10.0, span={"joint3": 5.5})
    assert info.value.joint == "joint3"
    with pytest.raises(InputError, match="unknown criterion"):
        ex.design_excitation(arm4, 10.0, criterion="A-optimal")
    with pytest.raises(InputError, match="one per joint"):
        ex.design_excitation(arm4, 10.0, margin=[0.1, 0.2])
