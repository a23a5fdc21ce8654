"""Identify a UR5 from a simulated log, starting from a wrong URDF, with `dynid identify`.

Shows the whole command-line workflow a user follows: `dynid simulate` makes a training and a
held-out log (18-bit encoders, torque noise of 1 LSB), a copy of the UR5 URDF gets its inertial
parameters perturbed (masses ±30 %, centres of mass ±2 cm, inertias ±40 %), and `dynid identify`
writes the corrected URDF, the report and the plots (the docs' `torque_fit.png` and
`parameters.png` come from this script). Run: ``python examples/identify_ur5_from_wrong_urdf.py
[OUT_DIR]``; everything (about 17 MB of logs, the URDFs, the report, the plots) goes into OUT_DIR,
by default ``out/identify_ur5_from_wrong_urdf`` under the current directory (``out/`` is ignored
by git). The docs' images are copied from there by hand.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from dynid import load_robot
from dynid.cli import main as dynid
from dynid.model.parametrization import perturb_bodies
from dynid.model.urdf_writer import write_identified_urdf


def main(out: Path) -> dict:
    """Run the workflow in ``out``; return the JSON report."""
    out.mkdir(parents=True, exist_ok=True)
    for name, seed in (("train", 1), ("validate", 2)):
        code = dynid(
            ["simulate", "--urdf", "ur5", "--out", str(out / f"{name}.npz"),
             "--excitation", "fourier", "--duration", "30", "--seed", str(seed), "--bits", "18"]
        )  # fmt: skip
        assert code == 0
    robot = load_robot("ur5")
    wrong = out / "ur5_wrong.urdf"
    write_identified_urdf(robot.model_path, wrong, robot, perturb_bodies(robot.model, seed=5))
    code = dynid(
        ["identify", "--urdf", str(wrong), str(out / "train.npz"),
         "--validate", str(out / "validate.npz"), "--out", str(out / "ur5_identified.urdf"),
         "--report", str(out / "report.json"), "--plots", str(out)]
    )  # fmt: skip
    assert code == 0
    return json.loads((out / "report.json").read_text())


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "out", nargs="?", type=Path, default=Path("out", "identify_ur5_from_wrong_urdf"),
        help="output directory (default: out/identify_ur5_from_wrong_urdf)",
    )  # fmt: skip
    out = parser.parse_args().out
    main(out)
    print(f"wrote {out}/: ur5_identified.urdf, report.json, torque_fit.png, parameters.png")
