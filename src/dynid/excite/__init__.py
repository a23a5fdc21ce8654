r"""Excitation design: optimised finite Fourier series within the robot's limits (Swevers et al.).

The set-point decides how well a log identifies the parameters. :func:`design_excitation` picks the
coefficients of a finite Fourier series per joint,

.. math:: q_j(t) = c_j + \sum_{k=1}^{H} a_{jk}\sin(k\omega_f t) + b_{jk}\cos(k\omega_f t),

so that q, q̇ and q̈ are analytic and periodic, the spectrum holds only the harmonics kω_f — the
paper insists that the set-point spectrum be limited for inverse-model identification — and the
information the torques carry about the identifiable parameters is as large as the limits
allow, without collisions.

- **Period** T = 2π/ω_f equals the duration or one of its divisors, so a log of the whole duration
  holds whole periods. By default the trajectory **starts and ends at rest** (q̇ = q̈ = 0 at t = 0,
  hence at every multiple of T): the first harmonic's coefficients are eliminated,
  :math:`a_{j1} = -\sum_{k\ge2} k a_{jk}`, :math:`b_{j1} = -\sum_{k\ge2} k^2 b_{jk}`
  (``rest=False`` frees them; the trajectory then starts and ends in the same moving state).
- **Band limit tied to the derivative filter.** The highest harmonic Hω_f must lie in the accurate
  passband of the filter identification will use (default the Harris filter M = 80, n = 4 at
  Δ = 1 ms): :math:`\max_{i\le 2} |G_i(\omega) - (i\omega)^i| / \omega^i \le` 1 % for every
  ω ≤ Hω_f, with G_i the filter's transmittance (eq. (18)).
- **Constraints at every sample.** Position (within a margin of the limits), span (peak-to-peak
  motion at most ``span``, default π, in a window the optimiser places), velocity and, optionally,
  acceleration limits are linear in the coefficients and are imposed on a grid of
  ``grid_points`` samples per period of the highest harmonic, tightened by the factor
  :math:`1 - (\omega_H \delta)^2 / 8` (δ the grid step): by Bernstein's inequality a trigonometric
  polynomial of degree H cannot exceed its grid maximum by more between samples, so the limits hold
  at every instant. The torque limits are checked through RNEA (friction included,
  :func:`dynid.dynamics.rigid.inverse_dynamics`) on 8 samples per period of the highest harmonic,
  with the analytic Jacobian of Pinocchio's ``computeRNEADerivatives``, and verified on the output
  grid (every Δ); a violation there tightens the bound and re-polishes. Every joint must also move:
  its RMS deviation from its mean is at least ``min_motion`` × half its span (see
  :data:`DEFAULT_MIN_MOTION`).
- **Objective** (:mod:`dynid.excite.criterion`, one table :data:`CRITERIA`):
  ``Criterion("dopt")`` (the default): D-optimality,
  :math:`-\frac1r\log\det(Y^T\Sigma^{-1}Y/K)` with each joint's rows weighted by its torque
  noise σ_j: independent of the base parameters chosen (a change of base multiplies every
  determinant by one constant); ``"iopt"``: the mean torque-prediction variance over test states
  of the working region (:mod:`dynid.excite.information`); ``"cond"``: the condition number of
  the base-parameter regressor (:mod:`dynid.identification.base`) stacked over one period, every
  column scaled to unit norm (so that it does not depend on the units of the parameters), which
  depends on which columns form the base (2.64 against 56 for the same UR5 trajectory);
  ``"logdet"``: D-optimality, :math:`-\log\det(Y^T W^2 Y / K)/r` with the rows of joint j in
  units of its effort limit (W = diag(1/τ_max)), which rewards large torques as well as
  independent columns. The condition number bounds the error amplification of least squares;
  column normalisation makes it blind to how *much* a column is excited, hence its motion floor
  (``Criterion.min_motion``).
- **Collisions** (:mod:`dynid.excite.collision`): self, floor and box obstacles from the model's
  collision geometry (convex hulls), verified on a dense grid; candidates and optima that collide
  are rejected or pulled back. **Execution** (:mod:`dynid.excite.transition`): moves from and
  back to a start pose, any output rate.
- **A smooth condition number.** σ_max/σ_min is not differentiable where the extreme singular
  values are multiple, and its optimum is exactly such a point (the smallest ones coalesce):
  SLSQP on log σ_max/σ_min stalled there, every start ending at its iteration limit. The
  optimiser minimises instead the smooth upper bound
  :math:`\frac{1}{2p}[\log\sum\lambda_i^p + \log\sum\lambda_i^{-p}]` of the eigenvalues λ = σ²
  of the normalised information matrix, which exceeds log σ_max/σ_min by at most (log r)/p,
  first at p = 20 (it shapes the whole spectrum), then at p = 100 (its ends): see
  :data:`SOFT_POWERS`. Starts are ranked by the condition number itself. Column normalisation
  and the logarithm keep the figure below ~1e2.
- **Gradient.** Exact, from the eigen-decomposition (:attr:`Objective.gradient`) and the
  derivatives of each sample's regressor along q_j, q̇_j, q̈_j (the regressor is linear in q̈
  and quadratic in q̇), chained through the Fourier basis: K (3n + 1) regressor rows per
  gradient instead of the K (nH + 1) of finite differences along every coefficient (verified
  against central differences in the tests).
- **Optimiser.** scipy's SLSQP from the best ``starts`` of ``screen × starts`` seeded random
  trajectories scaled into the limits (the criterion has many local optima). SLSQP's cost grows
  with the number of constraint rows, so redundant ones are left out: a joint whose span window
  is free gets the bound of its window's centre instead of position rows.

BLAS threads are limited to one during the design (``dynid._util.threads.serial_blas``): on small
matrices a shared machine's threaded BLAS is many times slower than one thread.

**Build, then solve.** A design is described by small option objects, each with good defaults,
and :func:`design_excitation` solves it::

    from dynid import load_robot
    from dynid.excite import Criterion, Environment, Limits, Search, design_excitation

    result = design_excitation(
        load_robot("ur5"), 20.0, limits=Limits(span=1.5, torque_fraction=0.7),
        criterion=Criterion("iopt"), environment=Environment(floor=-0.1), search=Search(seed=3),
    )

:class:`Series` (harmonics, base frequency, the filter's passband, rest conditions),
:class:`Limits`, :class:`Criterion`, :class:`Search` (seed, starts, iterations, grids, the
random baseline), :class:`Environment` (floor, obstacles, collision margin) and
:class:`Execution` (sampling period, start pose).

Modules, one concept each (see also :mod:`~dynid.excite.information`,
:mod:`~dynid.excite.terms`, :mod:`~dynid.excite.collision`, :mod:`~dynid.excite.transition`):
:mod:`~dynid.excite.passband` (the filter's accurate passband),
:mod:`~dynid.excite.frequencies` (base frequency and bandwidth), :mod:`~dynid.excite.basis`
(the Fourier basis), :mod:`~dynid.excite.limits` (the limits and their use),
:mod:`~dynid.excite.criterion` (the objective and its gradient on regressors),
:mod:`~dynid.excite.conditioning` (condition number along a motion),
:mod:`~dynid.excite.problem` (variables, constraints, starts), :mod:`~dynid.excite.optimise`
(SLSQP from screened starts), :mod:`~dynid.excite.design` (:func:`design_excitation`),
:mod:`~dynid.excite.result` (what it returns), :mod:`~dynid.excite.baseline` (the random
baseline), :mod:`~dynid.excite.trajectory_csv` (the CSV). Each module owns its defaults and its
option object.
"""

from dynid.excite.baseline import random_fourier
from dynid.excite.collision import (
    DEFAULT_COLLISION_MARGIN,
    Box,
    CollisionChecker,
    CollisionReport,
    Environment,
    parse_box,
)
from dynid.excite.conditioning import condition_number
from dynid.excite.criterion import (
    CRITERIA,
    DEFAULT_MIN_MOTION,
    DEFAULT_TORQUE_NOISE,
    SOFT_POWER,
    SOFT_POWERS,
    Criterion,
    Objective,
)
from dynid.excite.design import design_excitation
from dynid.excite.frequencies import DEFAULT_HARMONICS, DEFAULT_LONGEST_PERIOD, Series
from dynid.excite.information import InformationReference, identifiable_basis, working_states
from dynid.excite.limits import DEFAULT_MARGIN, DEFAULT_SPAN, JointLimits, Limits, design_limits
from dynid.excite.optimise import Search
from dynid.excite.passband import DEFAULT_FILTER, PASSBAND_TOLERANCE, passband_edge
from dynid.excite.result import ExcitationResult, StartResult
from dynid.excite.trajectory_csv import write_trajectory
from dynid.excite.transition import Execution, Transition

__all__ = [
    "CRITERIA",
    "DEFAULT_COLLISION_MARGIN",
    "DEFAULT_FILTER",
    "DEFAULT_HARMONICS",
    "DEFAULT_LONGEST_PERIOD",
    "DEFAULT_MARGIN",
    "DEFAULT_MIN_MOTION",
    "DEFAULT_SPAN",
    "DEFAULT_TORQUE_NOISE",
    "PASSBAND_TOLERANCE",
    "SOFT_POWER",
    "SOFT_POWERS",
    "Box",
    "CollisionChecker",
    "CollisionReport",
    "Criterion",
    "Environment",
    "ExcitationResult",
    "Execution",
    "InformationReference",
    "JointLimits",
    "Limits",
    "Objective",
    "Search",
    "Series",
    "StartResult",
    "Transition",
    "condition_number",
    "design_excitation",
    "design_limits",
    "identifiable_basis",
    "parse_box",
    "passband_edge",
    "random_fourier",
    "working_states",
    "write_trajectory",
]
