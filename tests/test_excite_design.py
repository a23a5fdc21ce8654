"""Excitation design end to end: limits met, better conditioned and identified than random."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest
import scipy.linalg

import dynid.excite as ex
from dynid import load_robot
from dynid.dynamics.rigid import inverse_dynamics
from dynid.dynamics.terms import terms_from_flags
from dynid.exceptions import ConstraintError, InputError
from dynid.excite.criterion import criteria_help
from dynid.identification.base import structural_regressor
from dynid.identification.regressor import joint_torque_regressor


@pytest.fixture(scope="module")
def arm4():
    return load_robot("arm4")


@pytest.fixture(scope="module")
def small_design(arm4):
    """A quick design on arm4: 3 harmonics of 0.1 Hz over 10 s, one short start."""
    return ex.design_excitation(
        arm4, 10.0, series=ex.Series(harmonics=3),
        search=ex.Search(starts=1, screen=8, max_iterations=40, baseline=8, seed=1),
    )  # fmt: skip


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
    assert res.joint_names == tuple(arm4.joint_names) and len(res.starts) == 1


#: ``small_design`` as the keyword-argument API made it before the option objects (commit
#: ea7d0c5: ``design_excitation(arm4, 10.0, harmonics=3, starts=1, screen=8, max_iterations=40,
#: baseline=8, seed=1)``): centre, sine and cosine coefficients [rad], condition number,
#: information, prediction variance [σ²], trajectory evaluations.
KEYWORD_DESIGN = {
    "center": [-0.5626086285762727, -0.841584669268427, -1.0634470165679972, -0.5299789833616889],
    "sine": [
        [0.3913726912244778, 0.9865392510215905, -0.7881503977558862],
        [-0.4412734303902713, -1.0299170572737464, 0.8337025149792545],
        [-0.3913726912244814, -0.9865392510215902, 0.7881503977558872],
        [0.5396728060107653, -0.845754071148608, 0.38394511209548354],
    ],
    "cosine": [
        [-0.3498181383796439, -0.4796053475207735, 0.25202661427363754],
        [0.15790944864198644, 0.2051261506083426, -0.10871267234170631],
        [-0.34981813837964587, -0.4796053475207719, 0.25202661427363704],
        [-0.8692585752704787, 0.09518408694533004, 0.054280247498795384],
    ],
    "figures": [7.484601528296116, 18170.48458485048, 18.942032541069338],
    "evaluations": 89,
}


def test_option_objects_reproduce_the_keyword_design(small_design):
    # The same numbers to 1e-12: the option objects changed how a design is described, not
    # what it computes (bitwise equal here; the tolerance leaves room for another BLAS build,
    # whose rounding SLSQP's 40 iterations amplify).
    sp = small_design.setpoint
    for name in ("center", "sine", "cosine"):
        np.testing.assert_allclose(getattr(sp, name), KEYWORD_DESIGN[name], rtol=1e-12, atol=1e-12)
    figures = [small_design.condition_number, small_design.information]
    figures.append(small_design.prediction_variance)
    np.testing.assert_allclose(figures, KEYWORD_DESIGN["figures"], rtol=1e-12)
    assert small_design.evaluations == KEYWORD_DESIGN["evaluations"]


def test_design_reports_its_figures_against_random_multisines(arm4, small_design):
    res = small_design
    # The design's evaluation grid: 200 samples per period (the figures are the same on a finer
    # one; the random trajectories' spans are measured on it).
    g = np.linspace(0, res.period, 200, endpoint=False)
    sp = res.setpoint
    cond = ex.condition_number(arm4, sp.position(g), sp.velocity(g), sp.acceleration(g))
    assert res.condition_number == pytest.approx(cond, rel=1e-9)
    lim = ex.design_limits(arm4)
    randoms = ex.random_fourier(
        sp, res.span, res.center, count=8, seed=1, points=200, velocity_limit=lim.velocity,
        acceleration_limit=lim.acceleration,
    )  # fmt: skip
    conds = [
        ex.condition_number(arm4, r.position(g), r.velocity(g), r.acceleration(g)) for r in randoms
    ]
    np.testing.assert_allclose(np.sort(conds), np.sort(res.baseline_condition_numbers))
    for r in randoms:  # the baseline keeps the velocity limits
        assert np.abs(r.velocity(g)).max(0).max() <= arm4.velocity_limit.max() * (1 + 1e-9)
    assert res.baseline_median == pytest.approx(np.median(conds))
    # The default D-criterion: more information and lower prediction variance than random.
    assert res.criterion == "dopt"
    assert res.information_ratio > 2.0 and res.variance_ratio < 0.6, res.summary()
    assert res.baseline_information.size == res.baseline_prediction_variance.size == 8


def test_random_fourier_has_the_requested_spans_and_centres(small_design):
    span = np.array([0.5, 1.0, 1.5, 2.0])
    center = np.array([0.1, -0.2, 0.3, 0.0])
    for r in ex.random_fourier(small_design.setpoint, span, center, count=4, seed=2):
        q = r.position(np.linspace(0, 10, 400, endpoint=False))
        np.testing.assert_allclose(q.max(0) - q.min(0), span, rtol=1e-12)
        np.testing.assert_allclose(0.5 * (q.max(0) + q.min(0)), center, atol=1e-12)
        np.testing.assert_allclose(r.velocity(np.array([0.0])), 0.0, atol=1e-12)
        assert r.harmonics == 3
        assert r.base_frequency == pytest.approx(small_design.setpoint.base_frequency, rel=1e-15)


@pytest.fixture(scope="module", params=["arm4", "ur5"])
def default_design(request):
    """``dynid excite``'s defaults (20 s, 6 harmonics of 0.1 Hz, seed 0) on arm4 and UR5."""
    robot = load_robot(request.param)
    return robot, ex.design_excitation(robot, 20.0, search=ex.Search(seed=0, baseline=60))


def _pivoted_base(robot, rank):
    """Another base: r standard columns by column-pivoted QR of another random regressor."""
    y = structural_regressor(robot.model, seed=41, n_samples=150)
    norms = np.linalg.norm(y, axis=0)
    scaled = y / np.where(norms > 1e-9 * norms.max(), norms, np.inf)
    _, _, piv = scipy.linalg.qr(scaled[:, ::-1], pivoting=True, mode="economic")
    return np.sort((y.shape[1] - 1 - piv)[:rank])


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_default_design_beats_random_multisines_in_another_base(default_design):
    """The issue's goals: det^(1/r) >= 2x and prediction variance <= 0.6x the random median.

    Computed here independently of dynid.excite.information: numpy on the regressor restricted
    to another base (pivoted QR), rows weighted by 1/σ = 20 /(N·m), test states uniform in the
    joint limits (less the margins, within one turn), velocities within the limits,
    accelerations within ±5 rad/s²; random multisines with the design's harmonics, spans and
    centres and the velocity limits (:func:`dynid.excite.random_fourier`).
    """
    robot, res = default_design
    assert res.collision is None or res.collision.free
    cols = _pivoted_base(robot, len(res.base_names))
    rng = np.random.default_rng(123)
    lo = np.maximum(robot.lower + 0.1, -np.pi)
    hi = np.minimum(robot.upper - 0.1, np.pi)
    n = robot.nq
    qt = lo + (hi - lo) * rng.random((300, n))
    dqt = robot.velocity_limit * rng.uniform(-1, 1, (300, n))
    ddqt = 5.0 * rng.uniform(-1, 1, (300, n))
    yt = joint_torque_regressor(robot.model, robot.data, qt, dqt, ddqt)[..., cols]
    yt = yt.reshape(-1, cols.size) * 20.0
    g = np.linspace(0, res.period, 400, endpoint=False)

    def figures(sp):
        y = (
            joint_torque_regressor(
                robot.model, robot.data, sp.position(g), sp.velocity(g), sp.acceleration(g)
            )[..., cols].reshape(-1, cols.size)
            * 20.0
        )
        m = y.T @ y / g.size
        return np.linalg.slogdet(m)[1] / cols.size, np.trace(yt @ np.linalg.solve(m, yt.T))

    randoms = ex.random_fourier(
        res.setpoint, res.span, res.center, count=60, seed=7, velocity_limit=robot.velocity_limit
    )
    design = figures(res.setpoint)
    rand = np.array([figures(r) for r in randoms])
    info_ratio = np.exp(design[0] - np.median(rand[:, 0]))
    var_ratio = design[1] / np.median(rand[:, 1])
    assert info_ratio >= 2.0 and var_ratio <= 0.6, (info_ratio, var_ratio, res.summary())
    # The design's own report agrees in kind (its own test states and random draws).
    assert res.information_ratio >= 2.0 and res.variance_ratio <= 0.6


@pytest.mark.parametrize("criterion", ["logdet", "cond", "iopt"])
def test_other_criteria_and_fixed_centre(arm4, criterion):
    res = ex.design_excitation(
        arm4, 10.0, series=ex.Series(harmonics=3),
        search=ex.Search(starts=1, screen=4, max_iterations=15, baseline=3),
        criterion=ex.Criterion(criterion),
        limits=ex.Limits(center={"joint2": 0.5}, span={"joint2": 1.0}),
    )  # fmt: skip
    q = res.sample(1e-2)[1]
    assert q[:, 1].min() >= 0.0 - 1e-9 and q[:, 1].max() <= 1.0 + 1e-9
    # Mean log eigenvalue of a Gram matrix with unit diagonal: ≤ 0 (AM-GM, trace = r).
    assert res.criterion == criterion and np.isfinite(res.log_det) and res.log_det <= 1e-12
    assert np.isfinite(res.information) and np.isfinite(res.prediction_variance)
    if criterion == "cond":  # the condition number keeps its motion floor
        span = ex.design_limits(arm4, ex.Limits(center={"joint2": 0.5}, span={"joint2": 1.0})).span
        rms = np.sqrt(((q - q.mean(0)) ** 2).mean(0))
        assert np.all(rms >= ex.DEFAULT_MIN_MOTION * span / 2 * (1 - 1e-3))


def test_design_for_a_model_with_friction_and_a_moving_start(arm4):
    res = ex.design_excitation(
        arm4, 10.0, series=ex.Series(harmonics=3, rest=False),
        search=ex.Search(starts=1, screen=4, max_iterations=20, baseline=3),
        terms=terms_from_flags(arm4.joint_names, True, "viscous+coulomb"),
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


def test_library_errors_name_the_joint(arm4):
    with pytest.raises(ConstraintError) as info:
        ex.design_excitation(arm4, 10.0, limits=ex.Limits(span={"joint3": 5.5}))
    assert info.value.joint == "joint3"
    with pytest.raises(InputError, match="unknown criterion"):
        ex.Criterion("A-optimal")
    with pytest.raises(InputError, match="one per joint"):
        ex.design_excitation(arm4, 10.0, limits=ex.Limits(margin=[0.1, 0.2]))


def test_the_package_face_exports_the_public_names():
    # Every name of the single module dynid.excite had before it became a package.
    names = {
        "CRITERIA", "DEFAULT_FILTER", "DEFAULT_HARMONICS", "DEFAULT_LONGEST_PERIOD",
        "DEFAULT_MARGIN", "DEFAULT_MIN_MOTION", "DEFAULT_SPAN", "PASSBAND_TOLERANCE",
        "SOFT_POWER", "SOFT_POWERS", "ExcitationResult", "StartResult", "condition_number",
        "design_excitation", "passband_edge", "random_fourier", "write_trajectory",
    }  # fmt: skip
    assert names <= set(ex.__all__) and all(hasattr(ex, n) for n in ex.__all__)
    assert ex.DEFAULT_SPAN == np.pi and tuple(ex.CRITERIA) == ("dopt", "iopt", "cond", "logdet")
    assert {"Box", "CollisionReport", "InformationReference", "design_limits"} <= set(ex.__all__)


def test_design_for_joint_terms_and_for_a_payload(arm4):
    quick = ex.Search(starts=1, screen=4, max_iterations=20, baseline=4)
    three = ex.Series(harmonics=3)
    res = ex.design_excitation(
        arm4, 10.0, series=three, search=quick, terms="armature,viscous,coulomb,offset"
    )
    assert {"joint1.offset", "joint4.fc", "joint4.fv"} <= set(res.base_names)
    assert res.terms["joint1"] == ["armature", "viscous", "coulomb", "offset"]
    assert np.isfinite(res.information) and res.information_ratio > 1.0
    pay = ex.design_excitation(arm4, 10.0, series=three, search=quick, payload="link4")
    # Only the columns of link4's body are unknown: its identifiable combinations.
    assert pay.payload == "link4" and all(n.startswith("link4.") for n in pay.base_names)
    assert 0 < len(pay.base_names) <= 10 and np.isfinite(pay.information)
    with pytest.raises(InputError, match="no link"):
        ex.design_excitation(arm4, 10.0, series=three, payload="hand")
    with pytest.raises(InputError, match="unknown joint term"):
        ex.design_excitation(arm4, 10.0, series=three, terms="armature,grease")


def test_a_criterion_is_one_entry_of_the_table(arm4, monkeypatch):
    # A new entry is all a criterion needs: Criterion, the optimiser and the figures use it.
    monkeypatch.setitem(ex.CRITERIA, "dopt2", replace(ex.CRITERIA["dopt"], name="dopt2"))
    quick = ex.Search(starts=1, screen=4, max_iterations=10, baseline=0, seed=1)
    options = {"series": ex.Series(harmonics=3), "search": quick}
    new = ex.design_excitation(arm4, 10.0, criterion=ex.Criterion("dopt2"), **options)
    old = ex.design_excitation(arm4, 10.0, **options)
    assert new.criterion == "dopt2" and old.criterion == "dopt"
    np.testing.assert_array_equal(new.setpoint.sine, old.setpoint.sine)
    assert "; dopt2: D-optimality" in criteria_help()  # dynid excite --help lists it


def test_option_objects_refuse_bad_values_in_one_line(arm4):
    for make, message in (
        (lambda: ex.Criterion("A-optimal"), "unknown criterion 'A-optimal'; use one of: dopt"),
        (lambda: ex.Criterion(min_motion=0.8), "min_motion must be in [0, 0.7)"),
        (lambda: ex.Search(starts=0), "starts must be an integer >= 1"),
        (lambda: ex.Search(grid_points=2.5), "grid_points must be an integer >= 4"),
        (lambda: ex.Limits(velocity_fraction=0.0), "velocity fraction must be > 0"),
        (lambda: ex.Limits(torque_fraction=-1.0), "torque fraction must be > 0"),
        (lambda: ex.Execution(dt=0.0), "dt must be > 0 [s]"),
        (lambda: ex.Environment(margin=-0.01), "collision margin must be >= 0"),
        (lambda: ex.design_excitation(arm4, 10.0, limits={"span": 1.0}),
         "limits must be a dynid.excite.Limits, got dict"),
    ):  # fmt: skip
        with pytest.raises(InputError, match=re.escape(message)) as info:
            make()
        assert "\n" not in str(info.value)
    with pytest.raises(ConstraintError, match="at least 2 harmonics"):
        ex.Series(harmonics=1)
    assert ex.Series(harmonics=1, rest=False).harmonics == 1
