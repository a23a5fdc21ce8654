"""Joint waveform plots: axes, lines, data, units, limits, file formats."""

import os
import subprocess
import sys
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest

from _viz_synthetic import sinusoid_log
from dynid import Log, load_robot
from dynid.exceptions import InputError
from dynid.plots.trajectories import plot_waveforms


@pytest.fixture(scope="module")
def arm4():
    return load_robot("arm4")


def _data_lines(ax):
    """The plotted signals (lines with more than two points; limit lines have two)."""
    return [line for line in ax.get_lines() if len(line.get_xdata()) > 2]


def test_positions_like_the_papers_fig4(arm4):
    log = sinusoid_log(arm4, duration=3.0, t0=1.0)
    fig = plot_waveforms(log)
    (ax,) = fig.axes
    lines = _data_lines(ax)
    assert [line.get_label() for line in lines] == list(log.joint_names)
    for j, line in enumerate(lines):
        np.testing.assert_array_equal(line.get_xdata(), log.t)
        np.testing.assert_array_equal(line.get_ydata(), log.q[:, j])
    assert ax.get_xlabel() == "t [s]" and ax.get_ylabel() == "q [rad]"
    assert ax.get_xlim() == (1.0, 4.0)
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == list(log.joint_names)
    assert fig.get_suptitle() == "synthetic"


def test_every_quantity_gets_its_axes_and_unit(arm4):
    log = sinusoid_log(arm4, duration=1.0)
    fig = plot_waveforms(log, quantities=("q", "dq", "ddq", "tau"), title="all")
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "q [rad]",
        "q̇ [rad/s]",
        "q̈ [rad/s²]",
        "τ [N·m]",
    ]
    for ax, values in zip(fig.axes, (log.q, log.dq, log.ddq, log.tau), strict=True):
        ydata = np.column_stack([line.get_ydata() for line in _data_lines(ax)])
        np.testing.assert_array_equal(ydata, values)
        lo, hi = ax.get_ylim()
        assert lo <= values.min() and hi >= values.max()
    assert [ax.get_xlabel() for ax in fig.axes] == ["", "", "", "t [s]"]


@pytest.mark.slow
def test_limits_are_drawn_only_where_the_motion_comes_near_them(arm4):
    t = np.linspace(0, 2, 201)
    q = 0.3 * np.sin(np.outer(t, [1, 2, 3, 4]))
    q[:, 0] = np.clip(4.0 * np.sin(t), 0.0, arm4.upper[0])  # joint1 reaches its upper limit
    log = Log(t, arm4.joint_names, q, np.zeros_like(q))
    (ax,) = plot_waveforms(log, robot=arm4).axes
    limit_lines = [line for line in ax.get_lines() if len(line.get_xdata()) == 2]
    drawn = sorted(float(line.get_ydata()[0]) for line in limit_lines)
    # Data span [-0.3, 3.14159]: the upper limits (2.6 for joints 2-4, π for joint 1) fall in the
    # view, the lower ones (-2.6, -π) do not.
    assert drawn == pytest.approx([2.6, 2.6, 2.6, 3.14159])
    colours = {line.get_color() for line in limit_lines if line.get_ydata()[0] > 3}
    assert colours == {"C0"}  # in joint1's colour
    lo, hi = ax.get_ylim()
    assert lo < -0.3 and lo > -2.6 and hi > 3.14159
    # A UR5 moving ±1 rad inside ±2π limits: no limit line, and the y-range fits the data.
    ur5 = load_robot("ur5")
    small = sinusoid_log(ur5, duration=1.0)
    (ax,) = plot_waveforms(small, robot=ur5).axes
    assert all(len(line.get_xdata()) > 2 for line in ax.get_lines())
    lo, hi = ax.get_ylim()
    assert small.q.min() - 0.5 < lo < small.q.min() and small.q.max() < hi < small.q.max() + 0.5


def test_robot_order_and_prismatic_units(tmp_path):
    urdf = tmp_path / "slide.urdf"
    urdf.write_text(
        """<robot name="slide"><link name="base"/>
        <joint name="slider" type="prismatic"><parent link="base"/><child link="cart"/>
        <axis xyz="1 0 0"/><limit lower="-0.5" upper="0.5" velocity="1" effort="100"/></joint>
        <link name="cart"><inertial><mass value="2"/>
        <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
        </robot>"""
    )
    robot = load_robot(urdf)
    log = sinusoid_log(robot, duration=1.0)
    fig = plot_waveforms(log, quantities=("q", "tau"), robot=robot)
    assert [ax.get_ylabel() for ax in fig.axes] == ["q [m]", "τ [N]"]
    arm4 = load_robot("arm4")
    base = sinusoid_log(arm4, duration=0.5)
    shuffled = base.select(("joint3", "joint1", "joint4", "joint2"))
    (ax,) = plot_waveforms(shuffled, robot=arm4).axes
    assert [line.get_label() for line in _data_lines(ax)] == list(arm4.joint_names)
    np.testing.assert_array_equal(_data_lines(ax)[0].get_ydata(), base.q[:, 0])


def test_bad_quantities(arm4):
    log = sinusoid_log(arm4, duration=0.5)
    bare = Log(log.t, log.joint_names, log.q, log.tau, source="bare.csv")
    with pytest.raises(InputError, match="unknown quantity 'v'"):
        plot_waveforms(log, quantities=("v",))
    with pytest.raises(InputError, match=r"bare.csv: has no dq to plot \(it holds: q, tau\)"):
        plot_waveforms(bare, quantities=("q", "dq"))
    with pytest.raises(InputError, match="at least one"):
        plot_waveforms(log, quantities=())


def test_png_svg_pdf_by_suffix_and_atomic_refusal(arm4, tmp_path):
    log = sinusoid_log(arm4, duration=0.5)
    plot_waveforms(log, path=tmp_path / "w.png")
    assert (tmp_path / "w.png").read_bytes()[:4] == b"\x89PNG"
    plot_waveforms(log, quantities=("q", "tau"), path=tmp_path / "w.svg")
    root = ElementTree.parse(tmp_path / "w.svg").getroot()
    assert root.tag.endswith("svg")
    assert sum(1 for e in root.iter() if e.get("id", "").startswith("axes_")) == 2
    plot_waveforms(log, path=tmp_path / "w.pdf")
    assert (tmp_path / "w.pdf").read_bytes()[:5] == b"%PDF-"
    with pytest.raises(InputError, match=r"unknown image format '\.jpg'"):
        plot_waveforms(log, path=tmp_path / "w.jpg")
    with pytest.raises(InputError, match="does not exist"):
        plot_waveforms(log, path=tmp_path / "no" / "w.png")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["w.pdf", "w.png", "w.svg"]


@pytest.mark.slow
def test_plots_need_neither_pyplot_nor_a_display():
    root = Path(__file__).resolve().parents[1]
    code = (
        f"import sys; sys.path.insert(0, {str(root / 'tests')!r}); import dynid; "
        "assert 'matplotlib' not in sys.modules; "
        "from dynid.plots.trajectories import plot_waveforms; "
        "assert 'matplotlib' not in sys.modules; "
        "from _viz_synthetic import sinusoid_log; "
        "plot_waveforms(sinusoid_log(dynid.load_robot('arm4'), 0.2)); "
        "assert 'matplotlib.pyplot' not in sys.modules; print('ok')"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("MPLBACKEND", "DISPLAY")}
    env["PYTHONPATH"] = os.pathsep.join([str(root / "src"), env.get("PYTHONPATH", "")])
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert run.returncode == 0, run.stderr
    assert run.stdout == "ok\n"
