"""Make the docs' visualisation images and measure the HTML export sizes.

Shows the `dynid plot` command (joint waveforms), `plot_method_errors` on the paper's published
estimates, and the meshcat HTML export of 20 s arm4 and UR5 logs. The logs are synthetic (smooth
sinusoids within the joint limits, torques by Pinocchio's RNEA, Gaussian torque noise). The
torque-fit and parameter figures come from a real identification instead:
examples/identify_ur5_from_wrong_urdf.py (`dynid identify --plots`).

    python examples/visualisation_gallery.py [OUT_DIR] [--html] [--screenshot] [--duration S]

The images go into OUT_DIR, by default ``out/visualisation_gallery`` under the current directory
(``out/`` is ignored by git): copy them into ``docs/img/`` by hand to update the docs. The HTML
sizes are always measured on 20 s logs.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

import dynid
from dynid.cli import main as dynid_main
from dynid.paper.run import PAPER_ESTIMATES, THETA_TRUE
from dynid.plots.identification import plot_method_errors

DEFAULT_OUT = Path("out", "visualisation_gallery")
THETA = np.array(THETA_TRUE)  # paper: [m1..m4 [kg], l1..l4 [m]]


def synthetic_log(robot, duration=20.0, dt=1e-3, freqs=(0.1, 0.3), phase=0.0, noise=0.0, seed=0):
    """Sinusoids within the limits (at most ±1 rad about the middle), RNEA torques + noise."""
    t = np.arange(round(duration / dt) + 1) * dt
    mid = 0.5 * (robot.lower + robot.upper)
    amp = np.minimum(0.35 * (robot.upper - robot.lower), 1.0)
    w = 2 * np.pi * np.linspace(*freqs, robot.nq)
    arg = w * t[:, None] + np.arange(robot.nq) + phase
    q, dq, ddq = mid + amp * np.sin(arg), amp * w * np.cos(arg), -amp * w**2 * np.sin(arg)
    data = robot.model.createData()
    tau_true = np.array([pin.rnea(robot.model, data, *s) for s in zip(q, dq, ddq, strict=True)])
    tau = tau_true + np.random.default_rng(seed).normal(0.0, noise, tau_true.shape)
    return dynid.Log(t, robot.joint_names, q, tau, dq=dq, ddq=ddq, tau_true=tau_true)


def identification_figures(out: Path, duration: float) -> None:
    """The paper's published estimates per method, as relative parameter errors."""
    names = ["m1", "m2", "m3", "m4", "l1", "l2", "l3", "l4"]
    plot_method_errors(
        {label: (np.array(est) - THETA) / THETA for label, est in PAPER_ESTIMATES.items()},
        names,
        title="Parameter errors per derivative method (paper's published estimates)",
        path=out / "method_errors.png",
    )


def html_sizes(out: Path, screenshot: bool) -> dict[str, float]:
    from dynid.viz import animate

    sizes = {}
    for name in ("arm4", "ur5"):
        robot = dynid.load_robot(name)
        log = synthetic_log(robot)
        for label, kwargs in {"default": {}, "fps10_thin1e-3": {"fps": 10, "thin": 1e-3}}.items():
            html = animate(robot, log, **kwargs)
            sizes[f"{name} {label}"] = len(html.encode()) / 1e6
        ghost = animate(robot, log, compare=synthetic_log(robot, phase=0.5))
        sizes[f"{name} with ghost"] = len(ghost.encode()) / 1e6
        if screenshot and name == "arm4":
            path = out / "view_arm4.html"
            path.write_text(ghost)
            _screenshot(path, out / "view_arm4.png", t=6.0)
            path.unlink()
    return sizes


def _screenshot(html: Path, png: Path, t: float) -> None:
    from playwright.sync_api import sync_playwright

    args = ["--no-sandbox", "--disable-gpu", "--disable-background-networking"]
    args += ["--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"]
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=args)
        page = browser.new_page(viewport={"width": 800, "height": 500})
        page.goto(html.as_uri())
        page.wait_for_function("() => window.viewer && viewer.animator.actions.length > 0")
        page.evaluate(f"() => {{ viewer.animator.pause(); viewer.animator.seek({t}); }}")
        page.wait_for_timeout(500)
        page.screenshot(path=str(png))
        browser.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "out", nargs="?", default=str(DEFAULT_OUT), help=f"output directory ({DEFAULT_OUT})"
    )
    parser.add_argument("--html", action="store_true", help="measure HTML export sizes")
    parser.add_argument("--screenshot", action="store_true", help="screenshot of the export")
    parser.add_argument("--duration", type=float, default=20.0, help="log duration [s] (20)")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log_path = out / "arm4_demo.csv"
    dynid.write_log(synthetic_log(dynid.load_robot("arm4"), args.duration), log_path)
    try:
        # The waveform figure comes from the command line, as a user would make it.
        code = dynid_main(["plot", str(log_path), "--urdf", "arm4", "--out", str(out)])
    finally:
        log_path.unlink()
    identification_figures(out, args.duration)
    if args.html or args.screenshot:
        for key, size in html_sizes(out, args.screenshot).items():
            print(f"{key}: {size:.2f} MB")
    return code


if __name__ == "__main__":
    sys.exit(main())
