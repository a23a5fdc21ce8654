"""The identified model on the public UR10e logs: what each written file predicts held out.

The development case of the project's "One identified model" issue: the UR10e dataset of Mamedov
et al. (GitHub ``shamilmamedov/dynamic_calibration``, converted at run time by
``examples/ur10e_dataset.py``; torque = current × the authors' drive gains), identified with the
defaults on ``ur-20_02_12-50sec_12harm`` (rows 355–5090) and validated on
``ur-20_01_17-ptp_10_points`` (rows 700–4200) and ``ur-20_02_19_15harm50sec`` (rows 101–5070).

Printed, per held-out log:

- the identified model through ``dynid predict`` (the model file, read with its extension);
- the URDF alone: the same file read as a standard consumer reads it
  (``load_robot(OUT, extensions=False)``: inertials, damping, friction);
- the input URDF;
- an independent implementation of the whole model from the documented term table: the model
  file parsed with lxml, the rigid bodies by Pinocchio's RNEA, every joint term written out here
  from the table of ``docs/model.md`` (no dynid code), on the same filtered samples;

then the masses against the input URDF's, and the time of the ``dynid identify`` command.

Run: PYTHONPATH=src python benchmarks/ur10e_model.py CHECKOUT [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import runpy
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
from lxml import etree

from dynid import load_robot, predict
from dynid.filters.spec import parse_filter
from dynid.logs import prepare_logs, read_log

ROOT = Path(__file__).resolve().parents[1]
RUNS = {
    "ur-20_02_12-50sec_12harm": (355, 5090),
    "ur-20_01_17-ptp_10_points": (700, 4200),
    "ur-20_02_19_15harm50sec": (101, 5070),
}
NS = {"dynid": "urn:dynid:model:1"}


def convert(checkout: Path, out: Path) -> list[Path]:
    """The three runs as dynid logs with the issue's row ranges, and the URDF, in ``out``."""
    example = runpy.run_path(str(ROOT / "examples" / "ur10e_dataset.py"))
    infos = {i.name: i for i in example["convert"](checkout, out, only=tuple(RUNS))}
    info = json.loads((out / "runs.json").read_text())
    gains = np.array(info["drive_gains"])
    paths = []
    for name, rows in RUNS.items():
        path = out / f"{name}.csv"
        example["convert_run"](checkout / infos[name].source, path, info["joints"], gains, rows)
        paths.append(path)
    return paths


def independent_torque(urdf: Path, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
    """The whole model's torques from the model file and the documented term table alone."""
    root = etree.parse(str(urdf)).getroot()
    model = pin.buildModelFromUrdf(str(urdf))
    settings = root.find("dynid:model", NS)
    eps = float(settings.get("eps", 0.01)) if settings is not None else 0.01
    vs = float(settings.get("stribeck_velocity", 0.05)) if settings is not None else 0.05
    for link in root.findall("link"):
        full = link.find("dynid:inertial", NS)
        if full is None:
            continue
        a = full.find("inertia").attrib
        inertia = np.array(
            [
                [float(a["ixx"]), float(a["ixy"]), float(a["ixz"])],
                [float(a["ixy"]), float(a["iyy"]), float(a["iyz"])],
                [float(a["ixz"]), float(a["iyz"]), float(a["izz"])],
            ]
        )
        origin = full.find("origin")
        xyz = np.array(origin.get("xyz", "0 0 0").split(), float)
        rpy = np.array(origin.get("rpy", "0 0 0").split(), float)
        rot = pin.rpy.rpyToMatrix(*rpy)
        body = pin.Inertia(float(full.find("mass").get("value")), xyz, rot @ inertia @ rot.T)
        frame = model.frames[model.getFrameId(link.get("name"))]
        model.inertias[frame.parentJoint] = frame.placement.act(body)
    model.armature[:] = model.damping[:] = model.friction[:] = 0.0
    data = model.createData()
    rigid = np.array([pin.rnea(model, data, *x) for x in zip(q, dq, ddq, strict=True)])
    tau = rigid.copy()
    joints = {j.get("name"): j.find("dynid:terms", NS) for j in root.findall("joint")}
    for k in range(1, model.njoints):
        v = model.joints[k].idx_v
        value = {n: float(x) for n, x in joints[model.names[k]].attrib.items()}
        w, a, load = dq[:, v], ddq[:, v], rigid[:, v]
        s = np.tanh(w / eps)
        motoring = load * w > 0
        tau[:, v] += (
            value.get("armature", 0.0) * a
            + value.get("fv", 0.0) * w
            + value.get("fc", 0.0) * s
            + value.get("offset", 0.0)
            + value.get("fc_dir", 0.0) * np.abs(s)
            + value.get("fs", 0.0) * s * np.exp(-((w / vs) ** 2))
            + value.get("fc_load_motoring", 0.0) * np.where(motoring, s * np.abs(load), 0.0)
            + value.get("fc_load_braking", 0.0) * np.where(~motoring, s * np.abs(load), 0.0)
        )
    return tau


def relative_rms(measured: np.ndarray, predicted: np.ndarray) -> float:
    """All joints pooled: sqrt(Σ RMS(τ − τ̂)² / Σ RMS(τ)²)."""
    return float(np.sqrt(np.sum((measured - predicted) ** 2) / np.sum(measured**2)))


def main() -> None:
    """Run the case and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkout", type=Path, help="a checkout of dynamic_calibration")
    parser.add_argument("--out", type=Path, help="working directory (default: a temporary one)")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="ur10e_model_"))
    out.mkdir(parents=True, exist_ok=True)
    train, *held = convert(args.checkout, out)
    model_file, report = out / "ur10e_identified.urdf", out / "report.json"
    cmd = [sys.executable, "-m", "dynid", "identify", "--urdf", str(out / "ur10e.urdf")]
    cmd += [str(train), "--out", str(model_file), "--report", str(report), "--validate"]
    t0 = time.perf_counter()
    subprocess.run([*cmd, *map(str, held)], check=True, capture_output=True)
    seconds = time.perf_counter() - t0
    rep = json.loads(report.read_text())
    full = load_robot(model_file)
    spec, dt = full.provenance["filter"], float(full.provenance["dt"])
    standard = load_robot(model_file, extensions=False)
    urdf = load_robot(out / "ur10e.urdf")
    print(f"dynid identify (defaults): {seconds:.2f} s as a whole command; filter {spec}")
    print(f"{'held-out log':<28} {'identified':>11} {'URDF alone':>11} {'input URDF':>11}"
          f" {'independent':>12}")  # fmt: skip
    for path in held:
        got = {}
        for name, model in (("full", full), ("urdf", standard), ("input", urdf)):
            got[name] = predict(model, path, filter=spec, dt=dt).fit.relative_rms
        segments = list(prepare_logs([read_log(path)], full, dt=dt))
        measured, predicted = [], []
        for seg in segments:
            f = parse_filter(spec, dt=seg.dt)
            d = f.apply(seg.q, axis=0)
            m = f.edge_samples
            keep = slice(m, seg.n_samples - m)
            measured.append(f.apply(seg.tau, axis=0)[0][keep])
            predicted.append(independent_torque(model_file, d[0][keep], d[1][keep], d[2][keep]))
        mine = relative_rms(np.concatenate(measured), np.concatenate(predicted))
        print(f"{path.stem:<28} {100 * got['full']:>10.3f}% {100 * got['urdf']:>10.3f}% "
              f"{100 * got['input']:>10.2f}% {100 * mine:>11.3f}%")  # fmt: skip
    values = {p["name"]: p for p in rep["parameters"]}
    print("masses: identified / input URDF (source of each)")
    links = [n[:-2] for n in values if n.endswith(".m")]
    for j, link in enumerate(links):
        ratio = values[f"{link}.m"]["value"] / urdf.model.inertias[j + 1].mass
        print(f"  {link:<18} {ratio:.4f}  ({values[f'{link}.m'].get('source', '-')})")


if __name__ == "__main__":
    main()
