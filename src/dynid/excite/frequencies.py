"""The Fourier series of a design: its harmonics, and a base frequency within the filter's passband.

:class:`Series` holds the options; :func:`design_frequencies` picks the base frequency (whole
periods in the duration) and checks that the highest harmonic lies in the bandwidth.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dynid.exceptions import ConstraintError, InputError
from dynid.excite.passband import DEFAULT_FILTER, PASSBAND_TOLERANCE

if TYPE_CHECKING:
    from dynid.filters.base import DerivativeFilter

__all__ = ["DEFAULT_HARMONICS", "DEFAULT_LONGEST_PERIOD", "Series", "design_frequencies"]

#: Default number of harmonics H. With the rest conditions the first harmonic's coefficients
#: are fixed by the others, so H = 6 leaves five free sine/cosine pairs per joint: the freedom of
#: Swevers' five-harmonic design.
DEFAULT_HARMONICS = 6
#: Longest default period [s] (Swevers' 0.1 Hz base frequency).
DEFAULT_LONGEST_PERIOD = 10.0


@dataclass(frozen=True)
class Series:
    r"""The finite Fourier series of a design, and the band its harmonics must stay in.

    Attributes:
        harmonics: number of harmonics H.
        base_frequency: ω_f/2π [Hz]; its period must divide the duration. ``None``: the lowest
            whole number of periods of at most :data:`DEFAULT_LONGEST_PERIOD` each (0.1 Hz for
            20 s) whose H-th harmonic lies within the bandwidth.
        bandwidth: highest frequency the harmonics may reach [Hz]; at most the filter's
            accurate passband, which is the default.
        rest: start and end at rest (q̇ = q̈ = 0), which fixes the first harmonic's
            coefficients (needs H ≥ 2); ``False``: the trajectory starts and ends in the same
            moving state.
        filter: the derivative filter identification will use, for the passband: a
            :class:`~dynid.filters.base.DerivativeFilter` or a
            :func:`~dynid.filters.spec.parse_filter` spec (built at the design's ``dt``).
        passband_tolerance: relative error defining the accurate passband (1 %;
            :func:`~dynid.excite.passband.passband_edge`).

    Raises:
        ConstraintError: rest conditions with fewer than 2 harmonics.
    """

    harmonics: int = DEFAULT_HARMONICS
    base_frequency: float | None = None
    bandwidth: float | None = None
    rest: bool = True
    filter: DerivativeFilter | str = DEFAULT_FILTER
    passband_tolerance: float = PASSBAND_TOLERANCE

    def __post_init__(self) -> None:
        if self.rest and self.harmonics < 2:
            raise ConstraintError(
                "a trajectory that starts and ends at rest needs at least 2 harmonics (the "
                "first one's coefficients are fixed by q̇(0) = q̈(0) = 0); use --harmonics 2 "
                "or more"
            )


def design_frequencies(
    duration: float,
    harmonics: int,
    base_frequency: float | None,
    bandwidth: float | None,
    passband: float,
    filter_name: str,
) -> tuple[float, float]:
    """(base frequency [Hz], bandwidth [Hz]) of a design, after checking them.

    The period T = 1/f_b equals the duration or one of its divisors, so a log of the whole
    duration holds whole periods; by default the shortest whole number of periods of at most
    :data:`~dynid.excite.DEFAULT_LONGEST_PERIOD` each whose highest harmonic lies within the
    bandwidth (default: the passband).

    Args:
        duration: length of the excitation [s].
        harmonics: number of harmonics H.
        base_frequency: the asked base frequency [Hz] (``None``: chosen as above).
        bandwidth: highest frequency allowed [Hz] (``None``: the passband).
        passband: edge of the filter's accurate passband [Hz].
        filter_name: the filter's name, for messages.

    Raises:
        ConstraintError: a bandwidth beyond the passband, a duration too short for the lowest
            harmonic or for H harmonics within the bandwidth, a period that does not divide the
            duration, a highest harmonic beyond the bandwidth.
        InputError: non-positive numbers.
    """
    if not (np.isfinite(duration) and duration > 0):
        raise InputError(f"duration must be > 0 [s], got {duration}")
    if not (isinstance(harmonics, (int, np.integer)) and harmonics >= 1):
        raise InputError(f"harmonics must be an integer >= 1, got {harmonics!r}")
    if bandwidth is None:
        bandwidth = passband
    elif not (np.isfinite(bandwidth) and bandwidth > 0):
        raise InputError(f"bandwidth must be > 0 [Hz], got {bandwidth}")
    elif bandwidth > passband * (1 + 1e-9):
        raise ConstraintError(
            f"bandwidth {bandwidth:.4g} Hz is beyond the accurate passband of {filter_name} "
            f"(1 % error of q̈ at {passband:.4g} Hz); lower --bandwidth or choose a filter with a "
            "wider passband (--filter, smaller M)"
        )
    lowest = 1.0 / duration
    if base_frequency is None:
        # The shortest whole number of periods no longer than DEFAULT_LONGEST_PERIOD each, within
        # the bandwidth.
        periods: float = max(1, int(np.ceil(duration / DEFAULT_LONGEST_PERIOD - 1e-9)))
        while periods > 1 and harmonics * periods / duration > bandwidth:
            periods -= 1
        base_frequency = periods / duration
    else:
        if not (np.isfinite(base_frequency) and base_frequency > 0):
            raise InputError(f"base frequency must be > 0 [Hz], got {base_frequency}")
        if base_frequency < lowest * (1 - 1e-9):
            raise ConstraintError(
                f"duration {duration:g} s is too short for the lowest harmonic: a base frequency "
                f"of {base_frequency:.4g} Hz has a period of {1 / base_frequency:.4g} s; use a "
                f"duration of at least {1 / base_frequency:.4g} s or a base frequency >= "
                f"{lowest:.4g} Hz"
            )
        periods = duration * base_frequency
        if abs(periods - round(periods)) > 1e-6 * max(1.0, periods):
            k = max(1, int(np.floor(periods)))
            raise ConstraintError(
                f"the period 1/{base_frequency:.6g} Hz does not divide the duration {duration:g} s "
                f"({periods:.4g} periods); use a base frequency of {k / duration:.6g} or "
                f"{(k + 1) / duration:.6g} Hz (whole periods)"
            )
        base_frequency = round(periods) / duration
    highest = harmonics * base_frequency
    if highest > bandwidth * (1 + 1e-9):
        if base_frequency <= lowest * (1 + 1e-9):
            raise ConstraintError(
                f"duration {duration:g} s is too short for {harmonics} harmonics within "
                f"{bandwidth:.4g} Hz: the lowest harmonic is 1/{duration:g} s = {lowest:.4g} Hz, "
                f"so harmonic {harmonics} is at {highest:.4g} Hz; use a duration of at least "
                f"{harmonics / bandwidth:.4g} s or fewer harmonics"
            )
        raise ConstraintError(
            f"harmonic {harmonics} of {base_frequency:.4g} Hz is at {highest:.4g} Hz, beyond the "
            f"bandwidth {bandwidth:.4g} Hz ({filter_name} is accurate to 1 % up to "
            f"{passband:.4g} Hz); lower the base frequency or the number of harmonics"
        )
    return float(base_frequency), float(bandwidth)
