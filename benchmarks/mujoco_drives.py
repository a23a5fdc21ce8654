"""Real drives: ``dynid identify`` on MuJoCo logs with armature, damping and dry friction.

An independent simulator (MuJoCo, menagerie's UR5e and Panda with their armature 0.1 and damping
200/15 and 1, plus a ``frictionloss`` per joint; see ``benchmarks/_mujoco_logs.py``) writes a
torque-driven training log and a held-out log of another seed. Per robot this prints:

- **defaults**: ``dynid identify --urdf perturbed.urdf train.csv --validate held.csv --out ...
  --report ...`` with no options (plus ``--dynid-args`` as a second row, if given);
- **best fit of the model class**: the same with ``--armature --friction viscous+coulomb
  --filter harris:M:4`` for each M of ``--m``, the best held-out relative RMS
  (``validation_total.relative_rms``) taken;
- **true parameters**: the truth evaluated by dynid's own torque model (Coulomb as
  f_c·tanh(q̇/ε)) on the held-out log filtered as that run filters it, with the MJCF's armature
  and with the armature the integrator acts with (Euler/implicit apply the damping at the
  end-of-step velocity: armature + h·damping);
- the goal (defaults within 15 % of the best fit), the stick–slip share (|q̇| < 0.03 rad/s, where
  ``frictionloss`` sticks and the tanh model cannot follow) and how much of each model's error
  sits there, the armature/damping/friction recovered per joint against the truth, timings.

Run: PYTHONPATH=src python benchmarks/mujoco_drives.py [--robot ur5e|panda|all] [--duration 24]
     [--seed 0] [--cache DIR] [--dynid-args "--armature --friction viscous+coulomb"]
     [--m 20,35,50,80,120] [--menagerie DIR] [--integrator NAME] [--json OUT]
Needs ``pip install mujoco`` and a menagerie checkout ($DYNID_MENAGERIE, default
/work/data/mujoco_menagerie; only the two XML files are read).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import _mujoco_logs as ml

GOAL = 1.15  # defaults within 15 % of the best fit of the model class
CLASS_ARGS = ("--armature", "--friction", "viscous+coulomb")


def run_identify(case: ml.Case, label: str, args: list[str], out_dir: Path) -> dict:
    """One ``dynid identify`` run on the case; its JSON report, exit code and wall time."""
    run = out_dir / label.replace(" ", "_").replace("=", "").replace("+", "plus")
    run.mkdir(parents=True, exist_ok=True)
    report, urdf = run / "report.json", run / "identified.urdf"
    for f in (report, urdf):
        f.unlink(missing_ok=True)
    cmd = [sys.executable, "-m", "dynid", "identify", "--urdf", str(case.perturbed)]
    cmd += [str(case.train), "--validate", str(case.held), "--out", str(urdf)]
    cmd += ["--report", str(report), *args]
    start = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    wall = time.perf_counter() - start
    if not report.is_file():
        err = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        return {"label": label, "args": args, "exit": proc.returncode, "wall": wall, "error": err}
    rep = json.loads(report.read_text())
    params = {p["name"]: p["value"] for p in rep["parameters"]}
    desc = rep["filter"]["description"]
    spec = None
    if desc.get("type") == "RegressionFilter":
        spec = f"{desc['window']}:{desc['half_width']}:{desc['order']}"
    val = rep["validation_total"]
    return {
        "label": label,
        "args": args,
        "exit": proc.returncode,
        "wall": wall,
        "seconds": rep["seconds"]["total"],
        "filter": rep["filter"]["name"],
        "filter_spec": spec,
        "held_out": val["relative_rms"],
        "held_out_nrmse": [j["nrmse"] for j in val["joints"]],
        "training": rep["training"]["relative_rms"],
        "self_check": None if rep["self_check"] is None else rep["self_check"].get("passed"),
        "params": params,
        "base": {b["expression"]: (b["value"], b["std"]) for b in rep.get("base_parameters", [])},
    }


def base_value(expression: str, values: dict[str, float]) -> float:
    """Value of a base-parameter expression (``"a + 0.1*b - 2e-05*c"``) at named parameters."""
    text = expression.replace(" - ", " + -").replace("+ -", "+ -")
    total = 0.0
    for term in text.split(" + "):
        coef, _, name = term.strip().rpartition("*")
        if coef in ("", "-"):
            coef, name = ("-1" if term.strip().startswith("-") else "1"), name.lstrip("-")
        total += float(coef) * values.get(name, 0.0)
    return total


def _pct(x: float | None, width: int = 8, digits: int = 3) -> str:
    if x is None or not np.isfinite(x):
        return f"{'-':>{width}}"
    return f"{100 * x:>{width}.{digits}g}"


def _num(x: float | None, width: int = 9) -> str:
    if x is None or not np.isfinite(x):
        return f"{'-':>{width}}"
    return f"{0.0 if abs(x) < 1e-9 else x:>{width}.4g}"


def bench_robot(robot: str, args: argparse.Namespace, cache: Path) -> dict:
    tag = f"{robot}-d{args.duration:g}-s{args.seed}" + (
        f"-{args.integrator}" if args.integrator else ""
    )
    start = time.perf_counter()
    existed = (cache / tag / "truth.json").is_file()
    case = ml.make_case(
        robot,
        cache / tag,
        duration=args.duration,
        seed=args.seed,
        menagerie=args.menagerie,
        integrator=args.integrator,
    )
    case_seconds = time.perf_counter() - start
    truth = case.truth
    joints = case.joints
    runs = [run_identify(case, "defaults", [], case.root / "runs")]
    if args.dynid_args:
        extra = shlex.split(args.dynid_args)
        runs.append(run_identify(case, "defaults + args", extra, case.root / "runs"))
    sweep = []
    for m in args.m:
        sweep.append(
            run_identify(
                case, f"class M={m}", [*CLASS_ARGS, "--filter", f"harris:{m}:4"], case.root / "runs"
            )
        )
    good = [r for r in sweep if "held_out" in r and r["held_out"] is not None]
    best = min(good, key=lambda r: r["held_out"]) if good else None

    # Truth and identified models through dynid's model on the held-out log, per filter.
    truth_models = {
        "truth": ml.true_parameters(case),
        "truth (effective armature)": ml.true_parameters(case, effective_armature=True),
    }
    figures: dict[str, dict] = {}
    for r in [*runs, *sweep]:
        if r.get("filter_spec") is None:
            continue
        spec = r["filter_spec"]
        if spec not in figures:
            figures[spec] = ml.held_out_figures(case, spec, truth_models)
        ident = ml.held_out_figures(case, spec, {"run": r["params"]})["run"]
        r["figures"] = ident
        r["truth"] = figures[spec]

    # ---- the table
    print(
        f"\n== {robot}: menagerie {ml.ARMS[robot].folder}, MuJoCo {truth['mujoco_version']}, "
        f"{truth['integrator']}, h = {1e3 * truth['settings']['timestep']:g} ms, logged every "
        f"{truth['settings']['decimation']} steps; {args.duration:g} s train (seed {args.seed}) "
        f"+ {args.duration:g} s held out (seed {args.seed + 1}) =="
    )
    print(
        f"case {'reused' if existed else 'written'} in {case_seconds:.1f} s: {case.root}  "
        f"(URDF vs mj_inverse {truth['urdf_vs_mj_inverse']:.1e} N·m; simulation "
        f"{sum(truth['simulation_seconds'].values()):.1f} s)"
    )
    print(
        f"{'run':<18} {'filter':<28} {'held-out %':>10} {'train %':>8} {'/ best':>7} "
        f"{'moving %':>8} {'stuck':>6} {'truth %':>8} {'wall s':>7} {'exit':>4}"
    )

    def row(r: dict) -> None:
        if "error" in r:
            print(f"{r['label']:<18} error: {r['error']}")
            return
        ratio = r["held_out"] / best["held_out"] if best else float("nan")
        fig = r.get("figures", {})
        stuck = np.mean(fig.get("stuck_residual_share", [np.nan]))
        true = r.get("truth", {}).get("truth (effective armature)", {}).get("relative_rms")
        print(
            f"{r['label']:<18} {r['filter']:<28} {_pct(r['held_out'], 10)} {_pct(r['training'])} "
            f"{ratio:>7.3g} {_pct(fig.get('moving_relative_rms'))} {100 * stuck:>5.0f}% "
            f"{_pct(true)} {r['wall']:>7.1f} {r['exit']:>4}"
        )

    for r in [*runs, *sweep]:
        row(r)
    if best is not None:
        t = best["truth"]
        print(f"{'best of the class':<18} {best['filter']:<28} {_pct(best['held_out'], 10)}")
        for name in truth_models:
            print(
                f"{name:<30} {'(same filter)':<16} {_pct(t[name]['relative_rms'], 10)} "
                f"{'':>8} {t[name]['relative_rms'] / best['held_out']:>7.3g} "
                f"{_pct(t[name]['moving_relative_rms'])} "
                f"{100 * np.mean(t[name]['stuck_residual_share']):>5.0f}%"
            )
        d = runs[0]
        if "held_out" in d:
            ratio = d["held_out"] / best["held_out"]
            print(
                f"goal: defaults within {100 * (GOAL - 1):.0f} % of the best fit: "
                f"{_pct(d['held_out'], 0)} % / {_pct(best['held_out'], 0)} % = {ratio:.3g}x "
                f"-> {'PASS' if ratio <= GOAL else 'FAIL'}"
            )
            if len(runs) > 1 and "held_out" in runs[1]:
                ratio = runs[1]["held_out"] / best["held_out"]
                print(
                    f"      defaults + {args.dynid_args!r}: {ratio:.3g}x -> "
                    f"{'PASS' if ratio <= GOAL else 'FAIL'}"
                )
    print(
        "('truth %': the true parameters (effective armature) through the run's filter; "
        "'moving %': the error over samples with filtered |q̇| ≥ 0.03 rad/s; 'stuck': share of the"
        " squared residual on the others, mean over joints)"
    )

    # ---- per joint
    shown = [r for r in [runs[0], *(runs[1:]), best] if r is not None and "params" in r]
    heads = ["defaults", "+args"][: len(runs)] + (["best"] if best else [])
    print(
        f"\nper joint (held-out NRMSE % ; stick–slip share of the held-out samples, |q̇| < "
        f"{ml.STICK_SLIP_SPEED} rad/s):"
    )
    print(f"{'joint':<22}" + "".join(f"{h:>10}" for h in heads) + f"{'truth':>10}{'stuck %':>9}")
    held_share = truth["stick_slip_share"]["held"]
    for j, name in enumerate(joints):
        cells = "".join(_pct(r["held_out_nrmse"][j], 10) for r in shown)
        tr = best["truth"]["truth"]["nrmse"][j] if best else None
        print(f"{name:<22}{cells}{_pct(tr, 10)}{100 * held_share[j]:>9.2f}")

    extra = runs[1] if len(runs) > 1 and "params" in runs[1] else None
    cols = [("best", best)] + ([("+args", extra)] if extra is not None else [])
    print(
        "\nrecovered per joint: truth (MJCF; the armature the integrator acts with) and "
        + " / ".join(c for c, _ in cols)
        + ":"
    )
    head = "".join(f"{c:>9}" for c, _ in cols)
    print(
        f"{'joint':<22}{'armature':>9}{'(eff.)':>8}{head}{'damping':>9}{head}{'friction':>9}{head}"
    )
    for j, name in enumerate(joints):

        def get(suffix: str, name: str = name) -> str:
            return "".join(
                _num(None if r is None else r["params"].get(f"{name}.{suffix}")) for _, r in cols
            )

        print(
            f"{name:<22}{_num(truth['armature'][j])}{_num(truth['effective_armature'][j], 8)}"
            f"{get('armature')}{_num(truth['damping'][j])}{get('fv')}"
            f"{_num(truth['frictionloss'][j])}{get('fc')}"
        )
    if best is not None:
        eff = ml.true_parameters(case, effective_armature=True)
        grouped = [
            (e, v)
            for e, v in best["base"].items()
            if ".armature" in e and e.strip() not in {f"{j}.armature" for j in joints}
        ]
        if grouped:
            print(
                "armatures regrouped with body inertias (not identifiable on their own); their "
                "base parameters, best fit vs truth (effective armature):"
            )
        for expr, (value, std) in grouped:
            short = expr if len(expr) < 62 else expr[:32] + " ... " + expr[-25:]
            print(
                f"  {short:<62} {value:>9.4g} ± {_num(std, 7).strip():<7} "
                f"{base_value(expr, eff):>9.4g}"
            )
    return {
        "robot": robot,
        "case": str(case.root),
        "case_seconds": case_seconds,
        "truth": {
            k: truth[k]
            for k in (
                "armature",
                "effective_armature",
                "damping",
                "frictionloss",
                "stick_slip_share",
                "integrator",
            )
        },
        "runs": [*runs, *sweep],
        "best": None if best is None else best["label"],
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", choices=[*ml.ARMS, "all"], default="all")
    parser.add_argument("--duration", type=float, default=24.0, help="seconds per log")
    parser.add_argument("--seed", type=int, default=0, help="training seed (held out: seed + 1)")
    parser.add_argument(
        "--cache",
        type=Path,
        default=None,
        help="directory for the cases (reused when the settings match; default: "
        "a temporary directory)",
    )
    parser.add_argument(
        "--dynid-args", default="", help="extra arguments for a second 'defaults + args' run"
    )
    parser.add_argument(
        "--m",
        type=lambda s: [int(v) for v in s.split(",")],
        default=[20, 35, 50, 80, 120],
        help="half-widths M of the harris:M:4 sweep (comma-separated)",
    )
    parser.add_argument("--menagerie", default=None, help="mujoco_menagerie checkout")
    parser.add_argument(
        "--integrator",
        default=None,
        help="MuJoCo integrator instead of menagerie's (Euler, RK4, implicit, implicitfast)",
    )
    parser.add_argument("--json", type=Path, default=None, help="write the results as JSON")
    args = parser.parse_args(argv)
    robots = list(ml.ARMS) if args.robot == "all" else [args.robot]
    with tempfile.TemporaryDirectory() as tmp:
        cache = args.cache or Path(tmp)
        results = [bench_robot(r, args, cache) for r in robots]
    if args.json:
        args.json.write_text(json.dumps(results, indent=2, default=float) + "\n")
    return 0


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    sys.exit(main())
