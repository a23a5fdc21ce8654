"""Figures of the regressive filters: the paper's Fig. 1 (frequency responses) and Fig. 2 (edges).

Figures use matplotlib's object-oriented API (:func:`dynid.plots._figure.new_figure`: no pyplot,
so no display is needed); the format follows the suffix of the path (``.png`` or ``.svg``) and
files are written atomically.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dynid._util.io import atomic_path
from dynid.exceptions import InputError
from dynid.filters.baselines import FiniteDifference
from dynid.filters.regression import RegressionFilter
from dynid.paper.experiments import quantize
from dynid.plots._figure import new_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["plot_boundary_effect", "plot_frequency_response"]

_FORMATS = (".png", ".svg")


def _check_suffix(path: str | os.PathLike[str]) -> Path:
    out = Path(path)
    if out.suffix.lower() not in _FORMATS:
        raise InputError(
            f"{out}: unsupported figure format {out.suffix or '(none)'}; use .png or .svg",
            file=str(out),
        )
    return out


def _save(fig: Figure, out: Path) -> Path:
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format=out.suffix.lower()[1:], dpi=120)
    return out


def plot_frequency_response(
    path: str | os.PathLike[str],
    half_width: int = 100,
    order: int = 3,
    dt: float = 1e-3,
    derivatives: tuple[int, ...] = (0, 1, 2),
) -> Path:
    r"""Fig. 1: :math:`|G_i(\omega)|` of Harris and rectangular filters against :math:`|\omega|^i`.

    Args:
        path: output file (``.png`` or ``.svg``).
        half_width: M [samples] of both filters.
        order: n of both filters.
        dt: sampling period Δ [s]; ω runs from 0.1 rad/s to the Nyquist frequency π/Δ.
        derivatives: which i to show, one panel each.

    Returns:
        The path written.
    """
    out = _check_suffix(path)
    omega = np.logspace(-1, np.log10(np.pi / dt), 800)
    harris = RegressionFilter(half_width, order, "harris", dt=dt)
    rect = RegressionFilter(half_width, order, "rectangular", dt=dt)
    g_h = np.abs(harris.frequency_response(omega))
    g_r = np.abs(rect.frequency_response(omega))
    ideal = np.abs(harris.ideal_response(omega))
    fig = new_figure(6.4, 2.3 * len(derivatives))
    axes = fig.subplots(len(derivatives), 1, sharex=True, squeeze=False)[:, 0]
    floor = 1e-12
    for ax, i in zip(axes, derivatives, strict=True):
        ax.loglog(omega, np.maximum(ideal[i], floor), "k--", lw=1.2, label=rf"ideal $|\omega|^{i}$")
        ax.loglog(omega, np.maximum(g_h[i], floor), lw=1.2, label=f"Harris $|G_{{h{i}}}|$")
        ax.loglog(
            omega, np.maximum(g_r[i], floor), lw=1.0, alpha=0.8, label=f"rectangular $|G_{i}|$"
        )
        ax.axvline(10.0, color="0.6", lw=0.8, ls=":")
        top = max(ideal[i].max(), g_h[i].max(), g_r[i].max())
        ax.set_ylim(max(top * 1e-9, floor), top * 3)
        ax.set_ylabel(f"i = {i}   [(rad/s)$^{i}$]" if i else "i = 0   [-]")
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(loc="lower left", fontsize=8)
    axes[-1].set_xlabel("ω [rad/s]   (dotted: ω = 10 rad/s)")
    axes[0].set_title(
        f"Regressive differential filters, M = {half_width}, n = {order}, Δ = {dt * 1e3:g} ms",
        fontsize=10,
    )
    return _save(fig, out)


def plot_boundary_effect(
    path: str | os.PathLike[str],
    half_width: int = 100,
    order: int = 3,
    dt: float = 1e-3,
    noise: float = 0.02,
    seed: int = 0,
    shown: float = 0.2,
) -> Path:
    """Fig. 2: the start of a noisy sin(10 t) before and after filtering (no shortening).

    The measured signal is sin(10 t) plus white noise of standard deviation ``noise``, quantized
    by a 16-bit A/D over [-1, 1]. The Harris filter with truncated edges (eq. (6)) gives an
    estimate from the very first sample; a conventional FIR filter of the same taps
    (``mode="valid"`` convolution) only starts after M samples. The lower panel shows the first
    derivative.

    Args:
        path: output file (``.png`` or ``.svg``).
        half_width: M [samples].
        order: n.
        dt: sampling period Δ [s].
        noise: standard deviation of the added noise [signal units].
        seed: seed of the noise.
        shown: length of the start shown [s].

    Returns:
        The path written.
    """
    out = _check_suffix(path)
    omega = 10.0
    t = np.arange(round(4 * shown / dt) + 2 * half_width + 1) * dt
    rng = np.random.default_rng(seed)
    measured = quantize(np.sin(omega * t) + noise * rng.standard_normal(t.size))
    filt = RegressionFilter(half_width, order, "harris", dt=dt)
    est = filt.apply(measured)
    valid = [np.convolve(measured, k[::-1], mode="valid") for k in filt.kernels[:2]]
    t_valid = t[half_width : t.size - half_width]
    diff = FiniteDifference(1, dt).apply(measured)[1]
    show = t <= shown
    show_v = t_valid <= shown
    fig = new_figure(6.4, 5.2)
    top, bottom = fig.subplots(2, 1, sharex=True)
    top.plot(t[show], measured[show], color="0.65", lw=0.7, label="measured (noisy, 16-bit)")
    top.plot(t[show], np.sin(omega * t[show]), "k--", lw=1.0, label="sin(10 t)")
    top.plot(t[show], est[0][show], lw=1.6, label=f"regressive a0 (Harris, M = {half_width})")
    top.plot(t_valid[show_v], valid[0][show_v], lw=1.0, ls="-.", label="same FIR, 'valid' output")
    top.set_ylabel("x [-]")
    top.legend(loc="lower right", fontsize=8)
    top.set_title("Boundary effect: the filtered signal is as long as the input", fontsize=10)
    bottom.plot(t[show], diff[show], color="0.75", lw=0.6, label="difference quotient")
    bottom.plot(t[show], omega * np.cos(omega * t[show]), "k--", lw=1.0, label="10 cos(10 t)")
    bottom.plot(t[show], est[1][show], lw=1.6, label="regressive a1")
    bottom.plot(t_valid[show_v], valid[1][show_v], lw=1.0, ls="-.", label="same FIR, 'valid'")
    spread = 3 * omega
    bottom.set_ylim(-spread, spread)
    bottom.set_ylabel("dx/dt [1/s]")
    bottom.set_xlabel("t [s]")
    bottom.legend(loc="lower left", fontsize=8, ncol=2)
    for ax in (top, bottom):
        ax.axvline(half_width * dt, color="0.6", lw=0.8, ls=":")
        ax.grid(True, alpha=0.3)
    return _save(fig, out)
