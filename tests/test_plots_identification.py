"""Identification plots: torque fit with residuals, parameters with error bars, method errors.

Reference numbers are the paper's (Cedro & Janecki, sections "Identification" and "Identification
and Measurement Noise"): θ = [50, 25, 15, 5, 0.4, 0.8, 0.6, 0.2] and the published estimates.
"""

import numpy as np
import pytest
from matplotlib.container import ErrorbarContainer

from dynid.exceptions import InputError
from dynid.plots.identification import plot_method_errors, plot_parameters, plot_torque_fit

NAMES = ["m1", "m2", "m3", "m4", "l1", "l2", "l3", "l4"]
UNITS = ["kg"] * 4 + ["m"] * 4
THETA = np.array([50, 25, 15, 5, 0.4, 0.8, 0.6, 0.2])
# Section "Identification": regressive filters, noise-free signals.
FILTERS = np.array([46.6791, 25.0535, 14.8852, 5.0470, 0.4096, 0.8005, 0.6011, 0.1992])
# Section "Identification and Measurement Noise": filters and finite differences, noisy signals.
FILTERS_NOISY = np.array([46.311, 25.0531, 14.8745, 5.0558, 0.4111, 0.8005, 0.6011, 0.1991])
FINITE_DIFF = np.array(
    [47.7121, 24.6767, 15.1828, 5.08051, 0.00819064, 0.799134, 0.595849, 0.200085]
)


def _fits(rng):
    t1, t2 = np.linspace(0, 4, 401), np.linspace(0, 3, 301)
    pred1 = np.column_stack([np.sin(t1), 10 * np.cos(t1), 0.1 * t1])
    pred2 = np.column_stack([np.sin(2 * t2), 10 * np.cos(t2), 0.1 * t2])
    meas1 = pred1 + rng.normal(0, 0.05, pred1.shape)
    meas2 = pred2 + rng.normal(0, 0.2, pred2.shape)
    return {"training": (t1, meas1, pred1), "validation": (t2, meas2, pred2)}


def test_torque_fit_layout_data_and_residuals():
    fits = _fits(np.random.default_rng(0))
    joints = ["a", "b", "c"]
    fig = plot_torque_fit(fits, joints, units=["N·m", "N·m", "N"], title="fit")
    axes = fig.axes
    assert len(axes) == 2 * 3 * 2  # (torque + residual) × joints × data sets
    per_set = len(axes) // 2
    for c, (label, (t, meas, pred)) in enumerate(fits.items()):
        block = axes[c * per_set : (c + 1) * per_set]
        for j in range(3):
            tax, rax = block[2 * j], block[2 * j + 1]
            measured, predicted = tax.get_lines()
            assert measured.get_label() == "measured" and predicted.get_linestyle() == "--"
            np.testing.assert_array_equal(measured.get_xdata(), t)
            np.testing.assert_array_equal(measured.get_ydata(), meas[:, j])
            np.testing.assert_array_equal(predicted.get_ydata(), pred[:, j])
            residual = rax.get_lines()[0]
            np.testing.assert_allclose(residual.get_ydata(), meas[:, j] - pred[:, j])
            rms = np.sqrt(np.mean((meas[:, j] - pred[:, j]) ** 2))
            unit = "N" if j == 2 else "N·m"
            assert f"RMS residual {rms:.3g} {unit}" in tax.get_title()
            assert tax.get_ylabel() == f"τ [{unit}]" and rax.get_ylabel() == f"res. [{unit}]"
            if j == 0:
                assert tax.get_title().startswith(f"{label}: a")
        assert block[-1].get_xlabel() == "t [s]" and block[-1].get_xlim() == (t[0], t[-1])
    # A joint's torque axes share their y-range across data sets.
    assert axes[0].get_shared_y_axes().joined(axes[0], axes[per_set])
    assert fig.get_suptitle() == "fit"


def test_torque_fit_shades_the_spans_of_external_torque_and_leaves_them_out_of_the_rms():
    t = np.linspace(0, 10, 1001)
    pred = np.column_stack([np.sin(t), np.cos(t)])
    meas = pred.copy()
    shaded = ((t > 2) & (t < 3)) | (t > 8)
    meas[shaded, 0] += 5.0  # a push and a lasting load on joint a, only inside the spans
    fig = plot_torque_fit({"training": (t, meas, pred, shaded)}, ["a", "b"])
    for ax in fig.axes:  # torque and residual axes of both joints
        spans = sorted(x for p in ax.patches for x in (p.get_x(), p.get_x() + p.get_width()))
        assert spans == pytest.approx([2.01, 2.99, 8.01, 10.0])
    assert "RMS residual 0 N·m" in fig.axes[0].get_title()  # the spans are left out
    with pytest.raises(InputError, match="external mask"):
        plot_torque_fit({"x": (t, meas, pred, shaded[:10])}, ["a", "b"])


def test_torque_fit_rejects_mismatched_shapes():
    t = np.linspace(0, 1, 11)
    with pytest.raises(InputError, match=r"'train'.*must both be \(samples=11, joints=2\)"):
        plot_torque_fit({"train": (t, np.zeros((11, 2)), np.zeros((11, 3)))}, ["a", "b"])
    with pytest.raises(InputError, match="at least one data set"):
        plot_torque_fit({}, ["a"])
    with pytest.raises(InputError, match="3 units for 2 joints"):
        plot_torque_fit({"x": (t, np.zeros((11, 2)), np.zeros((11, 2)))}, "ab", units=["N·m"] * 3)


def test_parameters_against_the_papers_reference():
    std = np.abs(FILTERS - THETA) / 3 + 1e-4
    fig = plot_parameters(NAMES, FILTERS, reference=THETA, std=std, units=UNITS, sigma=2.0)
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == 8
    for i, ax in enumerate(axes):
        (bars,) = [c for c in ax.containers if isinstance(c, ErrorbarContainer)]
        point, _caps, (segments,) = bars.lines
        assert point.get_ydata()[0] == FILTERS[i]
        (segment,) = segments.get_segments()
        np.testing.assert_allclose(
            segment[:, 1], [FILTERS[i] - 2 * std[i], FILTERS[i] + 2 * std[i]]
        )
        (reference,) = [line for line in ax.get_lines() if line.get_linestyle() == "--"]
        assert reference.get_ydata()[0] == THETA[i]
        rel = 100 * (FILTERS[i] - THETA[i]) / THETA[i]
        assert ax.get_title() == f"{NAMES[i]} [{UNITS[i]}]\n{rel:+.3g} %"
        lo, hi = ax.get_ylim()
        assert lo < min(THETA[i], FILTERS[i] - 2 * std[i]) and hi > FILTERS[i] + 2 * std[i]
    assert axes[0].get_title().endswith("-6.64 %")  # m1: 46.6791 vs 50 (paper, Identification)
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == ["reference", "identified ± 2σ"]


def test_parameters_without_reference_or_errors_and_grid_shape():
    names = [f"p{i}" for i in range(13)]
    fig = plot_parameters(names, np.arange(13.0))
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(fig.axes) == 18 and len(visible) == 13  # 6 columns × 3 rows, 5 hidden
    for i, ax in enumerate(visible):
        (bars,) = ax.containers
        assert bars.has_yerr is False and bars.lines[0].get_ydata()[0] == i
        assert ax.get_title() == f"p{i}"
    with pytest.raises(InputError, match="identified: 3 values for 2 parameters"):
        plot_parameters(["a", "b"], [1, 2, 3])
    with pytest.raises(InputError, match="1 units for 2 parameters"):
        plot_parameters(["a", "b"], [1, 2], units=["kg"])


@pytest.mark.slow
def test_method_errors_from_the_papers_estimates():
    errors = {
        "filters": (FILTERS - THETA) / THETA,
        "filters, noisy": (FILTERS_NOISY - THETA) / THETA,
        "finite differences, noisy": (FINITE_DIFF - THETA) / THETA,
    }
    fig = plot_method_errors(errors, NAMES, title="paper")
    (ax,) = fig.axes
    patches = ax.patches
    assert len(patches) == 3 * 8
    heights = np.array([p.get_height() for p in patches]).reshape(3, 8)
    np.testing.assert_allclose(heights, 100 * np.abs(np.array(list(errors.values()))))
    # The paper's point: finite differences under noise lose l1 (0.0082 m instead of 0.4 m).
    assert heights[2, 4] == pytest.approx(97.952, abs=1e-3)
    assert heights[1, 4] == pytest.approx(2.775, abs=1e-3)
    centres = np.array([p.get_x() + p.get_width() / 2 for p in patches]).reshape(3, 8)
    np.testing.assert_allclose(centres.mean(axis=0), np.arange(8), atol=1e-12)
    assert [t.get_text() for t in ax.get_xticklabels()] == NAMES
    assert ax.get_yscale() == "log" and ax.get_ylabel() == "|relative error| [%]"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == list(errors)
    with pytest.raises(InputError, match="filters: 7 values for 8 parameters"):
        plot_method_errors({"filters": np.zeros(7)}, NAMES)


@pytest.mark.slow
def test_identification_plots_write_images(tmp_path):
    fits = _fits(np.random.default_rng(1))
    plot_torque_fit(fits, ["a", "b", "c"], path=tmp_path / "fit.png")
    plot_parameters(NAMES, FILTERS, reference=THETA, path=tmp_path / "par.svg")
    plot_method_errors({"filters": (FILTERS - THETA) / THETA}, NAMES, path=tmp_path / "err.pdf")
    assert (tmp_path / "fit.png").read_bytes()[:4] == b"\x89PNG"
    assert "<svg" in (tmp_path / "par.svg").read_text()[:1000]
    assert (tmp_path / "err.pdf").read_bytes()[:5] == b"%PDF-"
