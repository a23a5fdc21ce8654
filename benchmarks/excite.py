"""Excitation design against random Fourier trajectories: conditioning, time, identification.

For each robot (arm4, UR5): design a 20 s excitation with the defaults of ``dynid excite``
(6 harmonics of 0.1 Hz, spans of at most π, RMS motion >= 0.2 × half the span, 80 % of the effort
limits), and compare it with random Fourier trajectories with the same harmonics and the same
per-joint span and centre (:func:`dynid.excite.random_fourier`):

1. the condition number of the column-normalised base regressor over one period (design vs the
   median of ``--random`` random trajectories), and the wall time of the design;
2. identification: the design (written to CSV and read back as ``dynid simulate --setpoint``
   does) and the first ``--runs`` random trajectories are simulated (16-bit A/D, σ = 1 LSB, PD
   with ω_n = ``--natural-frequency`` and gravity feed-forward, so that the arm follows the
   set-point), then identified with ``dynid.identification.engine.identify``: standard inertial
   parameters with the physically consistent method (error of the base parameters, as the
   relative torque error they make on random motions) and, for arm4, the paper's point-mass
   chain (largest relative error of the 8 parameters). Priors are perturbed by ±20 % per body
   (point masses: ±10 % / ±5 %) so that the prior term cannot pull the estimate to the truth.

Run: ``PYTHONPATH=src python benchmarks/excite.py [--robots arm4,ur5] [--runs 5] [--seed S]
[--harmonics H] [--design-only]``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from dynid.excite import (
    Criterion,
    Environment,
    Search,
    Series,
    condition_number,
    design_excitation,
    random_fourier,
    write_trajectory,
)
from dynid.filters.spec import parse_filter
from dynid.identification.base import structural_regressor
from dynid.identification.engine import identify
from dynid.identification.fitting import FitOptions
from dynid.model.parametrization import PointMassChain, StandardInertial
from dynid.model.robot import load_robot
from dynid.simulation.control import PD
from dynid.simulation.measurement import Measurement
from dynid.simulation.setpoints import TrajectorySetpoint
from dynid.simulation.simulator import simulate


def base_error(result, pi_true: np.ndarray, ys: np.ndarray) -> float:
    """‖Y_s (β̂ - β)‖ / ‖Y_s β‖ on the structural regressor's random motions [%]."""
    return 100 * result.base.torque_error(ys, result.beta, pi_true)


def run_robot(name: str, args: argparse.Namespace, tmp: Path) -> dict:
    robot = load_robot(name)
    t0 = time.perf_counter()
    series = Series() if args.harmonics is None else Series(harmonics=args.harmonics)
    design = design_excitation(
        robot,
        args.duration,
        series=series,
        criterion=Criterion(args.criterion, min_motion=args.min_motion),
        # The settings this benchmark's README table was measured with: four starts, no
        # collision checks, evaluated on 400 samples per period.
        search=Search(seed=args.seed, baseline=args.random, starts=4, evaluation_points=400),
        environment=Environment(self_collision=False),
    )
    seconds = time.perf_counter() - t0
    print(f"\n== {name}: designed in {seconds:.1f} s")
    print(design.summary())
    path = write_trajectory(design, tmp / f"{name}.csv", robot)
    setpoint = TrajectorySetpoint.from_csv(path, robot.joint_names)
    randoms = random_fourier(
        design.setpoint, design.span, design.center, count=args.runs, seed=args.seed + 1
    )
    centred = centred_median(robot, design, args)
    summary = {
        "robot": name,
        "design_seconds": seconds,
        "design": design.to_dict(),
        "cond_ratio": design.improvement,
        "centred_median": centred,
    }
    if not args.design_only:
        trajectories = [("design", setpoint)] + [(f"random {i}", r) for i, r in enumerate(randoms)]
        rows = identify_rows(robot, design, trajectories, args, point_masses=name == "arm4")
        summary.update(
            rows=rows,
            centred_ratio=centred / design.condition_number,
            ratios=ratios(rows),
        )
    print(
        f"  => condition number {design.condition_number:.3g} vs random median "
        f"{design.baseline_median:.3g}: {design.improvement:.2f}x lower (goal >= 5x); design "
        f"{seconds:.1f} s" + (" (goal <= 60 s)" if name == "ur5" else "")
    )
    if not args.design_only:
        print(
            "  => random median / design: "
            + ", ".join(f"{k} {v:.2f}x" for k, v in summary["ratios"].items())
        )
    return summary


def centred_median(robot, design, args: argparse.Namespace) -> float:
    """Median condition number of random trajectories centred at mid-range instead.

    A second baseline centred at mid-range (limited to ±π/2), as dynid simulate's default
    Fourier excitation is: the design also chooses where each joint moves.
    """
    mid = np.clip(0.5 * (robot.lower + robot.upper), -np.pi / 2, np.pi / 2)
    g = np.linspace(0, design.period, 400, endpoint=False)
    centred = [
        condition_number(robot, r.position(g), r.velocity(g), r.acceleration(g))
        for r in random_fourier(
            design.setpoint, design.span, mid, count=args.random, seed=args.seed
        )
    ]
    median = float(np.median(centred))
    print(
        f"  random trajectories centred at mid-range instead: median condition number "
        f"{median:.3g} ({median / design.condition_number:.2f}x the design's)"
    )
    return median


def identify_rows(
    robot, design, trajectories, args: argparse.Namespace, *, point_masses: bool
) -> list[dict]:
    """Simulate and identify every trajectory, the design first: one row of errors each.

    With ``point_masses``, the paper's point-mass chain is identified too (arm4).
    """
    param = StandardInertial(robot)
    pi_true = param.from_model(robot.model)
    rng = np.random.default_rng(args.seed + 2)
    truth = {
        "pi": pi_true,
        "prior": pi_true * np.repeat(rng.uniform(0.8, 1.2, param.nbodies), 10),
        "ys": structural_regressor(robot.model, seed=args.seed + 3),
    }
    chain = truth["chain"] = PointMassChain(robot) if point_masses else None
    levels = {
        "paper": Measurement(),
        "noisy": Measurement(torque_noise=args.torque_noise),
    }
    rows = []
    for label, sp in trajectories:
        g = np.linspace(0, design.period, 400, endpoint=False)
        if isinstance(sp, TrajectorySetpoint):
            designed = design.condition_number
        else:
            designed = condition_number(robot, sp.position(g), sp.velocity(g), sp.acceleration(g))
        row: dict = {"trajectory": label, "designed_cond": designed, "saturated": 0}
        for level, measurement in levels.items():
            errors = level_errors(robot, sp, measurement, args, truth, row, level)
            for key, values in errors.items():
                row[f"{level}_{key}"] = float(np.mean(values))
                row[f"{level}_{key}_draws"] = values
        rows.append(row)
        text = "; ".join(
            f"{level}: OLS {row[level + '_ols']:.3g} %, consistent "
            f"{row[level + '_consistent']:.3g} %"
            + (f", point masses {row[level + '_chain']:.3g} %" if chain is not None else "")
            + f" [{row[level + '_filter']}]"
            for level in levels
        )
        print(
            f"  {label:9s}: cond designed {designed:6.3g}, executed {row['executed_cond']:6.3g}; "
            f"{text} [saturated samples {row['saturated']}]",
            flush=True,
        )
    return rows


def level_errors(robot, sp, measurement, args, truth: dict, row: dict, level: str) -> dict:
    """The errors [%] of the fits of ``args.seeds`` simulations of one trajectory and level."""
    errors: dict[str, list[float]] = {}
    pi_true, prior, ys, chain = truth["pi"], truth["prior"], truth["ys"], truth["chain"]
    for seed in range(args.seeds):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            log = simulate(
                robot,
                sp,
                args.duration,
                seed=seed,
                controller=PD(natural_frequency=args.natural_frequency, gravity_feedforward=True),
                measurement=measurement,
            )
        meta = log.meta["measurement"]
        row["saturated"] += int(
            np.sum(meta["position_saturated"]) + np.sum(meta["torque_saturated"])
        )
        row["executed_cond"] = condition_number(
            robot, log.q_true[::10], log.dq[::10], log.ddq[::10]
        )
        if seed == 0:
            est = args.filter_name
            if est != "auto":
                est = parse_filter(est, dt=log.dt)
            fit = identify(robot, log, filter=est, prior=prior)
            # The filter chosen on the first noise draw serves every fit of this trajectory
            # and noise level (the automatic choice costs ~15 fits).
            chosen = fit.filter
            row[f"{level}_filter"] = fit.filter_name
        else:
            fit = identify(robot, log, filter=chosen, prior=prior)
        ols = identify(robot, log, filter=chosen, method="ols")
        errors.setdefault("consistent", []).append(base_error(fit, pi_true, ys))
        errors.setdefault("ols", []).append(base_error(ols, pi_true, ys))
        if chain is not None:
            theta = chain.from_model(robot.model)
            start = theta * np.array([1.1, 0.9, 1.1, 0.9, 1.05, 0.95, 1.05, 0.95])
            fit2 = identify(
                robot, log, parametrization=chain, filter=chosen, options=FitOptions(start=start)
            )
            errors.setdefault("chain", []).append(
                100 * float(np.max(np.abs(fit2.theta / theta - 1)))
            )
    return errors


def ratios(rows: list[dict]) -> dict[str, float]:
    """Random median over design of every figure (> 1: the design is better)."""
    rnd = rows[1:]
    keys = ["executed_cond"] + [
        k
        for k in rows[0]
        if k.startswith(("paper_", "noisy_")) and not k.endswith(("_filter", "_draws"))
    ]
    return {k: float(np.median([r[k] for r in rnd])) / rows[0][k] for k in keys}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default="arm4,ur5")
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--random", type=int, default=1000, help="random trajectories (cond)")
    parser.add_argument("--runs", type=int, default=5, help="random trajectories identified")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--harmonics", type=int, help="default: dynid excite's")
    parser.add_argument(
        "--design-only", action="store_true", help="condition numbers only, no identification"
    )
    parser.add_argument("--estimator", default="auto")
    parser.add_argument("--natural-frequency", type=float, default=25.0)
    parser.add_argument("--criterion", default="cond", choices=("cond", "logdet"))
    parser.add_argument("--min-motion", type=float, default=0.2)
    parser.add_argument("--seeds", type=int, default=2, help="noise draws per trajectory")
    parser.add_argument(
        "--torque-noise", type=float, default=0.5, help="σ of the noisy torque sensors [N·m]"
    )
    parser.add_argument("--json", help="write the figures to this file")
    args = parser.parse_args()
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.robots.split(","):
            out.append(run_robot(name, args, Path(tmp)))
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1, default=str))


if __name__ == "__main__":
    main()
