"""Defaults of the excitation design, shared by :mod:`dynid.excite` and ``dynid excite``.

Why this module is not ``dynid/excite/defaults.py``: importing any module of the ``dynid.excite``
package first runs the package face, which loads numpy, scipy-based code and every module of the
design; ``dynid --help`` builds the parser of every command, so ``dynid.cli.excite`` must get
its defaults without that. This module imports nothing (``math`` only), so the library and the
command line read the same numbers from one place. The public names are re-exported by
:mod:`dynid.excite`; use them from there.
"""

from __future__ import annotations

import math

__all__ = [
    "CRITERIA",
    "DEFAULT_BASELINE",
    "DEFAULT_FILTER",
    "DEFAULT_GRID_POINTS",
    "DEFAULT_HARMONICS",
    "DEFAULT_LONGEST_PERIOD",
    "DEFAULT_MARGIN",
    "DEFAULT_MAX_ITERATIONS",
    "DEFAULT_MIN_MOTION",
    "DEFAULT_SPAN",
    "DEFAULT_STARTS",
    "DEFAULT_TORQUE_FRACTION",
    "DEFAULT_TORQUE_NOISE",
    "PASSBAND_TOLERANCE",
]

#: Objectives of the design, the default first: D-optimality with rows weighted by the torque
#: noise, I-optimality (mean torque-prediction variance over the working region), the condition
#: number of the column-normalised base regressor, D-optimality with rows in units of the effort
#: limits (the older "logdet"). See :mod:`dynid.excite.criterion`.
CRITERIA = ("dopt", "iopt", "cond", "logdet")
#: σ of the torque noise the D- and I-criteria weight each joint's rows with [N·m].
DEFAULT_TORQUE_NOISE = 0.05
#: The filter the passband criterion assumes by default: the Harris filter M = 80, n = 4 (at
#: Δ = 1 ms, 80 ms of half-width: the pilot filter of the automatic filter choice).
DEFAULT_FILTER = "harris:80:4"
#: Largest relative error of G_0, G_1, G_2 accepted up to the highest harmonic.
PASSBAND_TOLERANCE = 0.01
#: Default distance kept from the position limits [rad].
DEFAULT_MARGIN = 0.1
#: Default largest peak-to-peak motion of a joint [rad]: half a turn. URDF limits are often those
#: of a joint that may turn freely (UR5: ±2π), and nothing here knows the floor or the robot's own
#: links; a wider motion is asked for with ``span`` (``inf``: the whole range).
DEFAULT_SPAN = math.pi
#: Default floor on every joint's motion: RMS deviation from its mean ≥ 0.2 × half its span. The
#: column-normalised condition number does not see how *much* a column is excited, only how
#: independent it is: without a floor the optimiser left arm4's joint 1 within 0.1 rad, and its
#: torque then drowned in the sensor noise.
DEFAULT_MIN_MOTION = 0.2
#: Default number of harmonics H. With the rest conditions the first harmonic's coefficients
#: are fixed by the others, so H = 6 leaves five free sine/cosine pairs per joint: the freedom of
#: Swevers' five-harmonic design. With H = 5 (four free pairs) the UR5 designs reached condition
#: numbers 2.80-2.88, 3.8-4.9x below random trajectories (seeds 0-2); with H = 6, 2.52-2.63 and
#: 5.3-5.7x for four seeds in five (README).
DEFAULT_HARMONICS = 6
#: Longest default period [s] (Swevers' 0.1 Hz base frequency).
DEFAULT_LONGEST_PERIOD = 10.0
#: Default share of the effort limits the torque along the trajectory may use (room for the
#: tracking controller).
DEFAULT_TORQUE_FRACTION = 0.8
#: Default number of optimiser starts (that succeed: a failed start is replaced by the next
#: candidate). Two: with the D-criterion four UR5 starts ended within 16 % of each other in
#: det^(1/r), but the identification from a simulated run was not as steady: the best-scored
#: start alone (UR5 and arm4, seed 0) gave held-out torque errors 0.95x and 4.6x the random median,
#: the better of two 0.32x and 0.33x (README). Each start costs 5-15 s on the loaded machine.
DEFAULT_STARTS = 2
#: Default SLSQP iterations per start and per power of the smooth condition number.
DEFAULT_MAX_ITERATIONS = 200
#: Default number of random trajectories the design is rated against (their figures took 24 s of
#: a 69 s UR5 design, profiled on the loaded machine, with 500 at 400 samples each; the design's
#: ratios to their median are 50x, far from any threshold a draw of 200 could cross).
DEFAULT_BASELINE = 200
#: Default constraint samples per period of the highest harmonic.
DEFAULT_GRID_POINTS = 16
