"""Which interpolation should resample jittery logs? Error after differentiation, per method.

A smooth joint trajectory (sum of sinusoids up to 2 Hz, like an excitation trajectory) is sampled at
jittered stamps (true values at the true, jittered instants), quantised like a 17-bit encoder or
with white noise, resampled onto the uniform 1 kHz grid by each method, and differentiated with a
Savitzky-Golay filter (scipy.signal.savgol_filter, window 101, order 3; the regressive filter with
a rectangular window). Errors are against the same filter applied to the noise-free signal on the
uniform grid: RMS error of q and of q̈ relative to the RMS of each (%). "uniform" is the baseline:
the same noise on truly uniform stamps (what the filter leaves of the noise alone); "none" pretends
the jittery stamps were uniform. Without noise ("exact"), only the interpolation error remains.

A second table bridges one long step (a dropout) of h seconds in a sinusoid of frequency f sampled
at 1 kHz on either side: the largest error inside the step, relative to the amplitude, for f·h
from 0.02 to 0.25 (the automatic gap rule of dynid.logs.timing bridges up to h = 1/(8 f_m)).

Run: PYTHONPATH=src python benchmarks/log_resampling.py
"""

import numpy as np
from scipy.interpolate import Akima1DInterpolator, CubicSpline, PchipInterpolator
from scipy.signal import savgol_filter

DT = 1e-3
K = 30_000
FREQS = np.array([0.1, 0.3, 0.5, 0.9, 1.3, 2.0])
AMPS = np.array([0.8, 0.4, 0.3, 0.2, 0.1, 0.05])

METHODS = {
    "linear": lambda x, y, xi: np.interp(xi, x, y),
    "akima": lambda x, y, xi: Akima1DInterpolator(x, y)(xi),
    "makima": lambda x, y, xi: Akima1DInterpolator(x, y, method="makima")(xi),
    "pchip": lambda x, y, xi: PchipInterpolator(x, y)(xi),
    "cubic": lambda x, y, xi: CubicSpline(x, y)(xi),
    "none": None,
}


def signal(t, phase):
    return (AMPS * np.sin(2 * np.pi * FREQS * t[:, None] + phase)).sum(axis=1)


def run(jitter, kind, noise, seed=0):
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0, 2 * np.pi, FREQS.size)
    grid = np.arange(K) * DT
    if kind == "uniform":
        stamps = grid + rng.uniform(-jitter, jitter, K) * DT
    else:
        stamps = grid + np.clip(rng.normal(0, jitter, K), -0.49, 0.49) * DT
    stamps = np.sort(stamps)
    inside = grid[(grid >= stamps[0]) & (grid <= stamps[-1])]

    def measure(t):
        y = signal(t, phase)
        if noise == "exact":
            return y
        if noise == "encoder":
            step = 2 * np.pi / 2**17
            return np.round(y / step) * step
        return y + rng.normal(0, noise, t.size)

    y = measure(stamps)
    clean = signal(inside, phase)
    ref0 = savgol_filter(clean, 101, 3)
    ref2 = savgol_filter(clean, 101, 3, deriv=2, delta=DT)
    cut = slice(200, -200)
    out = {}
    for name, fn in {"uniform": "uniform", **METHODS}.items():
        if fn == "uniform":
            yi = measure(inside)
        elif fn is None:
            yi = y[: inside.size]
        else:
            yi = fn(stamps, y, inside)
        e0 = savgol_filter(yi, 101, 3) - ref0
        e2 = savgol_filter(yi, 101, 3, deriv=2, delta=DT) - ref2
        out[name] = (
            100 * np.sqrt(np.mean(e0[cut] ** 2)) / np.sqrt(np.mean(ref0[cut] ** 2)),
            100 * np.sqrt(np.mean(e2[cut] ** 2)) / np.sqrt(np.mean(ref2[cut] ** 2)),
        )
    return out


def bridge(fh, method, f=2.0):
    """Largest error inside one step of h = fh / f [s] (1 kHz either side), over 13 phases."""
    h = fh / f
    t = np.r_[np.arange(-200, 1) * DT, h + np.arange(0, 200) * DT]
    ti = np.linspace(0, h, 50)
    worst = 0.0
    for phase in np.linspace(0, np.pi, 13):
        y = np.sin(2 * np.pi * f * t + phase)
        yi = METHODS[method](t, y, ti)
        worst = max(worst, float(np.max(np.abs(yi - np.sin(2 * np.pi * f * ti + phase)))))
    return worst


def main():
    print("RMS error added by resampling, % of RMS (q / ddq); K = 30000 samples at 1 kHz")
    names = ["uniform", *METHODS]
    print(f"{'jitter':>16} {'noise':>8} " + " ".join(f"{m:>17}" for m in names))
    for kind, jitter in [
        ("uniform", 0.05),
        ("uniform", 0.2),
        ("uniform", 0.4),
        ("gauss", 0.1),
        ("gauss", 0.3),
    ]:
        for noise in ("exact", "encoder", 1e-3):
            res = run(jitter, kind, noise)
            label = f"{kind} ±{jitter:g}Δ" if kind == "uniform" else f"gauss σ={jitter:g}Δ"
            cells = " ".join(f"{res[m][0]:7.1e}/{res[m][1]:7.1e}".rjust(17) for m in names)
            print(f"{label:>16} {noise!s:>8} {cells}")
    print()
    print("Bridging one dropout of h s in sin(2π f t), 1 kHz either side: max error / amplitude")
    bridged = [m for m in METHODS if METHODS[m] is not None]
    print(f"{'f·h':>6} " + " ".join(f"{m:>9}" for m in bridged))
    for fh in (0.02, 0.05, 0.1, 0.125, 0.25):
        print(f"{fh:>6g} " + " ".join(f"{bridge(fh, m):9.2e}" for m in bridged))


if __name__ == "__main__":
    main()
