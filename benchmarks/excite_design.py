"""Excitation design against random multisines, by measures independent of the base.

For each robot (UR5 from example-robot-data, the bundled arm4): design with the defaults of
``dynid excite --duration 20`` (D-optimality, 6 harmonics of 0.1 Hz, spans of at most π, the URDF
velocity limits, 80 % of the effort limits, collision checks where the URDF has collision
geometry) and compare it with ``--random`` random multisines with the same harmonics, the
design's per-joint spans and centres and the same velocity limits
(:func:`dynid.excite.random_fourier`). Everything below is computed here, not taken from the
design's report:

1. **information** det(M)^(1/r), M = YᵀY/K with σ = 0.05 N·m on every joint, and **prediction
   variance** tr(Y_t M⁻¹ Y_tᵀ)/N_t at 400 test states uniform in the joint limits (less 0.1 rad,
   within one turn), velocities within the limits, accelerations within ±5 rad/s²; both in a
   base of r standard columns chosen by column-pivoted QR of a random regressor (not dynid's
   base). Ratios design / random median.
2. **identification**: the design and the first ``--runs`` random multisines are simulated
   once exactly (PD tracking with gravity feed-forward, ω_n = ``--natural-frequency``, default
   25 rad/s as ``dynid excite`` suggests), then measured
   ``--draws`` times (19-bit converters, positions over [−π, π) and torques over ±2 × the
   effort limits, 0.05 N·m torque noise, seeds 0..draws-1) and identified (``dynid.identify``
   with its defaults: filter and joint terms chosen automatically); error: the relative
   held-out torque error ‖Y_h(β̂ − β)‖/‖Y_h β‖ along 3 other random multisines. Ratio: median
   over the draws of design / median over the random trajectories.
3. **design time** (wall clock, whatever else the machine is doing).

Run: ``PYTHONPATH=src python benchmarks/excite_design.py [--robots ur5,arm4] [--random 500]
[--runs 5] [--draws 5] [--seed 0] [--natural-frequency 25] [--json OUT.json]``.
"""

from __future__ import annotations

import argparse
import json
import time
import warnings

import numpy as np
import scipy.linalg

from dynid.excite import Search, design_excitation, random_fourier
from dynid.identification.base import structural_regressor
from dynid.identification.engine import identify
from dynid.identification.regressor import joint_torque_regressor
from dynid.model.parametrization import StandardInertial
from dynid.model.robot import load_robot
from dynid.simulation.control import PD
from dynid.simulation.measurement import Measurement
from dynid.simulation.simulator import simulate

SIGMA = 0.05  # [N·m]


def other_base(robot, rank: int) -> np.ndarray:
    """r standard columns by column-pivoted QR of another random regressor (columns reversed)."""
    y = structural_regressor(robot.model, seed=2024, n_samples=200)
    norms = np.linalg.norm(y, axis=0)
    scaled = y / np.where(norms > 1e-9 * norms.max(), norms, np.inf)
    _, _, piv = scipy.linalg.qr(scaled[:, ::-1], pivoting=True, mode="economic")
    return np.sort((y.shape[1] - 1 - piv)[:rank])


def invariant_figures(robot, cols, sp, period, test) -> tuple[float, float]:
    """(det(M)^(1/r), mean prediction variance [σ²]) of a set-point in the base ``cols``."""
    t = np.linspace(0.0, period, 400, endpoint=False)
    y = (
        joint_torque_regressor(
            robot.model, robot.data, sp.position(t), sp.velocity(t), sp.acceleration(t)
        )[..., cols].reshape(-1, cols.size)
        / SIGMA
    )
    m = y.T @ y / t.size
    info = float(np.exp(np.linalg.slogdet(m)[1] / cols.size))
    var = float(np.trace(test @ np.linalg.solve(m, test.T)) / test.shape[0])
    return info, var


def held_out_error(robot, sp, duration, args, heldout, pi_true) -> list[float]:
    """Held-out torque errors of identifications from one simulation measured ``draws`` times."""
    exact = simulate(
        robot,
        sp,
        duration,
        seed=0,
        controller=PD(natural_frequency=args.natural_frequency, gravity_feedforward=True),
        measurement=Measurement.exact(),
    )
    errors = []
    for draw in range(args.draws):
        # Converters of 19 bits over ±2 × the effort limit: the tracking controller adds to the
        # 80 % of RNEA torque the design allows, and a clipped torque would ruin any fit.
        eff = 2.0 * robot.effort_limit
        meas = Measurement(bits=19, torque_noise=SIGMA, torque_range=np.c_[-eff, eff])
        q, tau, _ = meas.apply(robot, exact.q_true, exact.tau_true, rng=draw)
        log = type(exact)(t=exact.t, joint_names=exact.joint_names, q=q, tau=tau)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fit = identify(robot, log)
        errors.append(fit.base.torque_error(heldout, fit.beta, pi_true))
    return errors


def run_robot(name: str, args: argparse.Namespace) -> dict:
    robot = load_robot(name)
    t0 = time.perf_counter()
    design = design_excitation(robot, 20.0, search=Search(seed=args.seed))
    seconds = time.perf_counter() - t0
    r = len(design.base_names)
    cols = other_base(robot, r)
    rng = np.random.default_rng(321)
    n = robot.nq
    lo = np.maximum(robot.lower + 0.1, -np.pi)
    hi = np.minimum(robot.upper - 0.1, np.pi)
    qt = lo + (hi - lo) * rng.random((400, n))
    dqt = robot.velocity_limit * rng.uniform(-1, 1, (400, n))
    ddqt = 5.0 * rng.uniform(-1, 1, (400, n))
    test = joint_torque_regressor(robot.model, robot.data, qt, dqt, ddqt)[..., cols]
    test = test.reshape(-1, r) / SIGMA
    randoms = random_fourier(
        design.setpoint, design.span, design.center, count=args.random, seed=args.seed + 1,
        velocity_limit=robot.velocity_limit,
    )  # fmt: skip
    d_info, d_var = invariant_figures(robot, cols, design.setpoint, design.period, test)
    rand = np.array([invariant_figures(robot, cols, sp, design.period, test) for sp in randoms])
    out = {
        "robot": name,
        "design_seconds": seconds,
        "information_ratio": d_info / float(np.median(rand[:, 0])),
        "variance_ratio": d_var / float(np.median(rand[:, 1])),
        "design_information": d_info,
        "design_variance": d_var,
        "random_information_median": float(np.median(rand[:, 0])),
        "random_variance_median": float(np.median(rand[:, 1])),
        "reported": {
            "information_ratio": design.information_ratio,
            "variance_ratio": design.variance_ratio,
            "collision": None if design.collision is None else design.collision.summary(),
            "notes": list(design.notes),
        },
    }
    print(f"[{name}] designed in {seconds:.1f} s; " + design.summary().replace("\n", "\n  "))
    print(
        f"[{name}] another base ({r} pivoted-QR columns): det^(1/r) {out['information_ratio']:.2f}x"
        f", prediction variance {out['variance_ratio']:.3f}x the median of {args.random} random "
        "multisines",
        flush=True,
    )
    if args.runs and args.draws:
        pi_true = StandardInertial(robot).from_model(robot.model)
        hold = random_fourier(
            design.setpoint, design.span, design.center, count=3, seed=args.seed + 99,
            velocity_limit=robot.velocity_limit,
        )  # fmt: skip
        th = np.linspace(0, design.period, 300, endpoint=False)
        heldout = np.concatenate([
            joint_torque_regressor(robot.model, robot.data, h.position(th), h.velocity(th),
                                   h.acceleration(th)).reshape(-1, pi_true.size)
            for h in hold
        ])  # fmt: skip
        t1 = time.perf_counter()
        mine = held_out_error(robot, design.setpoint, 20.0, args, heldout, pi_true)
        theirs = [
            held_out_error(robot, sp, 20.0, args, heldout, pi_true) for sp in randoms[: args.runs]
        ]
        per_draw = np.median(np.array(theirs), axis=0)  # median over the random trajectories
        ratios = np.array(mine) / per_draw
        out.update(
            identification_design=mine,
            identification_random=theirs,
            identification_ratio_per_draw=ratios.tolist(),
            identification_ratio=float(np.median(mine) / np.median(theirs)),
            identification_seconds=time.perf_counter() - t1,
        )
        print(
            f"[{name}] held-out torque error: design {100 * np.median(mine):.3g} % (median of "
            f"{args.draws} draws), random {100 * np.median(theirs):.3g} % (median of "
            f"{args.runs} trajectories x {args.draws} draws): {out['identification_ratio']:.2f}x; "
            f"per draw {', '.join(f'{x:.2f}' for x in ratios)}",
            flush=True,
        )
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--robots", default="ur5,arm4")
    p.add_argument("--random", type=int, default=500)
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--draws", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--natural-frequency",
        type=float,
        default=25.0,
        help="ω_n of the simulated PD tracking [rad/s] (dynid excite's hint: 25)",
    )
    p.add_argument("--json")
    args = p.parse_args()
    results = [run_robot(name, args) for name in args.robots.split(",")]
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
