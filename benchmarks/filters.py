"""Speed of RegressionFilter.apply against scipy's Savitzky-Golay filter (issue 2, section 3).

N = 1e6 samples, M = 100, n = 3, Δ = 1 ms: one ``apply`` (all 4 outputs) against four calls of
``scipy.signal.savgol_filter(x, 201, 3, deriv=i, delta=dt, mode="interp")``, interleaved in one
process, median of several runs; then a 4-channel signal (N × 4) in one call against the same
four savgol calls along axis 0; then the peak memory of one apply (tracemalloc) against the size
of its output. Goal: ratio >= 8.

Run: PYTHONPATH=src python benchmarks/filters.py [--samples N] [--repeats R] [--workers W]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
import tracemalloc

import numpy as np
from scipy.signal import savgol_filter

from dynid import RegressionFilter


def _savgol_all(x: np.ndarray, half_width: int, order: int, dt: float) -> list[np.ndarray]:
    return [
        savgol_filter(x, 2 * half_width + 1, order, deriv=i, delta=dt, mode="interp", axis=0)
        for i in range(order + 1)
    ]


def _interleaved(cases: dict, repeats: int) -> dict[str, tuple[float, float]]:
    """(median, min) wall time [s] of each case, the cases run in turn ``repeats`` times."""
    times: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(repeats):
        for name, fn in cases.items():
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    return {name: (statistics.median(v), min(v)) for name, v in times.items()}


def _report(results: dict[str, tuple[float, float]]) -> None:
    base_med, base_min = next(iter(results.values()))
    for name, (med, low) in results.items():
        print(
            f"  {name:<42} median {med * 1e3:7.1f} ms  ratio {base_med / med:5.1f}x"
            f"   (min {low * 1e3:7.1f} ms, ratio {base_min / low:5.1f}x)"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=1_000_000)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--workers", type=int, default=2, help="threads for the extra FFT run")
    args = parser.parse_args()
    n, half_width, order, dt = args.samples, 100, 3, 1e-3
    rng = np.random.default_rng(0)
    t = np.arange(n) * dt
    x = np.sin(10 * t) + 1e-3 * rng.standard_normal(n)
    x4 = np.stack([np.sin((5 + 3 * j) * t) for j in range(4)], axis=1) + 1e-3 * rng.standard_normal(
        (n, 4)
    )

    harris = RegressionFilter(half_width, order, "harris", dt=dt)
    rect = RegressionFilter(half_width, order, "rectangular", dt=dt, edges="interp")
    threaded = RegressionFilter(half_width, order, "harris", dt=dt, workers=args.workers)
    for f in (harris, rect, threaded):
        f.apply(x[:10_000])  # build the edge kernels outside the timings

    # Same operation as scipy (rectangular window, interp edges): check before timing.
    ours, ref = rect.apply(x), _savgol_all(x, half_width, order, dt)
    diff = max(float(np.max(np.abs(ours[i] - ref[i])) / np.max(np.abs(ref[i]))) for i in range(4))

    print(f"load average (1, 5, 15 min): {os.getloadavg()} on {os.cpu_count()} CPUs")
    print(f"N = {n}, M = {half_width}, n = {order}, {args.repeats} interleaved runs, median")
    print(f"rectangular + interp vs savgol_filter: max relative difference {diff:.1e}\n")

    one = _interleaved(
        {
            "savgol_filter x4 (1 channel)": lambda: _savgol_all(x, half_width, order, dt),
            "RegressionFilter harris": lambda: harris.apply(x),
            "RegressionFilter rectangular+interp": lambda: rect.apply(x),
            f"RegressionFilter harris, workers={args.workers}": lambda: threaded.apply(x),
        },
        args.repeats,
    )
    _report(one)

    four = _interleaved(
        {
            "savgol_filter x4 (4 channels, axis=0)": lambda: _savgol_all(x4, half_width, order, dt),
            "RegressionFilter harris (N x 4, one call)": lambda: harris.apply(x4),
        },
        args.repeats,
    )
    print()
    _report(four)
    # The same cases back to back (each repeated before the next starts): on virtual machines
    # the first touch of freshly mapped pages can dominate 100 MB outputs; reusing them is cheap.
    back = {}
    for name, fn in (
        (
            "savgol_filter x4 (4 channels, back to back)",
            lambda: _savgol_all(x4, half_width, order, dt),
        ),
        ("RegressionFilter harris (N x 4, back to back)", lambda: harris.apply(x4)),
    ):
        back.update(_interleaved({name: fn}, args.repeats))
    _report(back)

    for label, fn, signal in (
        ("1 channel", lambda: harris.apply(x), x),
        ("4 channels", lambda: harris.apply(x4), x4),
    ):
        tracemalloc.start()
        result = fn()
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        print(
            f"\npeak memory of apply ({label}): {peak / 2**20:.1f} MiB for an output of "
            f"{result.nbytes / 2**20:.1f} MiB (input {signal.nbytes / 2**20:.1f} MiB)",
            end="",
        )
        del result
    print()


if __name__ == "__main__":
    main()
