r"""Joint terms chosen from the data: forward selection by cross-validated torque error.

Real joints need terms the rigid-body model lacks (:mod:`dynid.dynamics.terms`), but which ones
differs per joint and per robot, and a term the data do not support only adds variance. The
selection:

1. The candidate terms of every joint are added to the rigid body; the base parameters of that
   full model (:mod:`dynid.identification.base`) tell which terms can be told apart from the links
   at
   all (the first joint's rotor inertia adds to its link's, for instance): those that cannot are
   reported as not separable and never selected.
2. The filtered samples are cut into ``folds`` contiguous blocks of time; the least-squares data
   of each block are QR-reduced once (:class:`~dynid.identification.reduced.ReducedData`), weighted
   per joint by the residual level of the full model (Gautier's weights), so that any subset of
   columns is fitted on all blocks but one and scored on that one by small products only.
3. Starting from the rigid body alone, the term (joint, kind) that lowers the summed held-out
   error most is added, as long as it lowers it by at least ``min_gain`` of its value; the
   reason for each step (its error before and after) is reported.

Held-out blocks of time rather than an information criterion: filtered residuals are correlated
over a window, and a model that lacks an effect leaves residuals correlated over the whole log,
so counting samples as independent (AIC, BIC) would accept nearly every term.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import TYPE_CHECKING, cast

import numpy as np
import scipy.linalg

from dynid.dynamics.terms import TERMS, JointTerms
from dynid.identification.fitting import reduce_samples
from dynid.identification.linear import fit_reduced, joint_weights
from dynid.identification.reduced import ReducedData
from dynid.identification.samples import Samples, auto_stride, filter_logs, usable_segments
from dynid.identification.structure import LinearStructure
from dynid.identification.term_selection import FOLDS, MIN_GAIN, TermSelection
from dynid.model.parametrization import StandardInertial

if TYPE_CHECKING:
    from dynid.filters.base import DerivativeFilter
    from dynid.logs.base import Log
    from dynid.model.robot import Robot

__all__ = ["CANDIDATES", "FOLDS", "MIN_GAIN", "TermSelection", "select_joint_terms"]

#: The terms the selection may give a joint.
CANDIDATES = TERMS
#: Samples used by the selection (after decimation): enough for the error of a few dozen terms.
MAX_SAMPLES = 8000


def _folds(samples: Samples, folds: int) -> list[np.ndarray]:
    """Sample indices of ``folds`` contiguous blocks of the stacked samples."""
    edges = np.linspace(0, samples.n_samples, folds + 1).astype(int)
    return [np.arange(a, b) for a, b in itertools.pairwise(edges)]


class _CrossValidation:
    """Held-out errors of column subsets, from per-block QR-reduced, weighted data."""

    def __init__(self, blocks: Sequence[ReducedData], weights: np.ndarray) -> None:
        self.held = [b.stacked(weights) for b in blocks]
        self.train = []
        for i in range(len(blocks)):
            others = [self.held[k] for k in range(len(blocks)) if k != i]
            a = np.vstack([np.column_stack(ab) for ab in others])
            # mode="r" returns R alone; numpy's stubs type every mode as the (Q, R) pair.
            r = cast(np.ndarray, np.linalg.qr(a, mode="r"))
            self.train.append((r[:, :-1], r[:, -1]))
        self.total = float(sum(np.sum(b**2) for _, b in self.held))

    def error(self, columns: Sequence[int]) -> float:
        """Summed held-out weighted squared error of a fit on ``columns``, over all blocks."""
        cols = list(columns)
        out = 0.0
        for (a_tr, b_tr), (a_ho, b_ho) in zip(self.train, self.held, strict=True):
            a = a_tr[:, cols]
            scale = np.linalg.norm(a, axis=0)
            scale = np.where(scale > 0, scale, 1.0)
            # QR with column pivoting (LAPACK gelsy): 4x faster than the SVD of np.linalg.lstsq.
            beta = scipy.linalg.lstsq(
                a / scale, b_tr, cond=1e-10, lapack_driver="gelsy", check_finite=False
            )[0]
            beta = beta / scale
            out += float(np.sum((a_ho[:, cols] @ beta - b_ho) ** 2))
        return out


def select_joint_terms(
    robot: Robot,
    logs: Sequence[Log],
    filter: DerivativeFilter,
    *,
    candidates: Sequence[str] = CANDIDATES,
    folds: int = FOLDS,
    min_gain: float = MIN_GAIN,
    trim_edges: bool = True,
    prior: np.ndarray | None = None,
    max_samples: int = MAX_SAMPLES,
) -> TermSelection:
    """Choose each joint's terms from the data (see the module docstring).

    Args:
        robot: the robot; its model's rigid body is the reference of the load term.
        logs: uniform-period segments with the robot's joints in order.
        filter: the derivative filter (the same low-pass for positions and torques).
        candidates: the terms each joint may get (a subset of :data:`dynid.dynamics.terms.TERMS`).
        folds: contiguous blocks of time for the cross-validation.
        min_gain: the least relative gain of held-out error that adds a term.
        trim_edges: drop the filter's edge samples of every segment.
        prior: rigid-body parameters of the reference model (default: the robot's).
        max_samples: cap on the samples used after decimation.
    """
    joints = tuple(robot.joint_names)
    rigid = StandardInertial(robot)
    reference = np.asarray(rigid.from_model(robot.model) if prior is None else prior, dtype=float)
    full = JointTerms.uniform(joints, candidates).with_load_reference(reference[: 10 * len(joints)])
    param = StandardInertial(robot, terms=full)
    structure = LinearStructure.of(robot.model, param)
    base = structure.base
    nb10 = 10 * (robot.model.njoints - 1)
    groups: dict[tuple[int, str], list[int]] = {}
    separable = set()
    for col, (j, term) in enumerate(full.columns_of):
        index = nb10 + col
        hits = np.flatnonzero(base.independent == index)
        if hits.size:
            groups[(j, term)] = [int(hits[0])]
            separable.add((j, term))
    not_separable = tuple(
        (joints[j], term) for j, term in full.columns_of if (j, term) not in separable
    )
    rigid_cols = [i for i, c in enumerate(base.independent) if c < nb10]
    kept, _ = usable_segments(logs, filter, trim_edges=trim_edges)
    total = sum(log.n_samples for log in kept)
    stride = max(auto_stride(filter), -(-total // max_samples))
    samples = filter_logs(kept, filter, stride=stride, trim_edges=trim_edges)
    data = reduce_samples(robot, samples, structure).columns(base.independent)
    weights = joint_weights(rms=fit_reduced(data).residual_rms)
    blocks = [
        reduce_samples(robot, samples.take(idx), structure).columns(base.independent)
        for idx in _folds(samples, folds)
    ]
    cv = _CrossValidation(blocks, weights)
    chosen = list(rigid_cols)
    current = cv.error(chosen)
    start = current
    steps: list[tuple[str, str, float, float]] = []
    remaining = dict(groups)
    rejected = None
    while remaining:
        trials = {key: cv.error(chosen + cols) for key, cols in remaining.items()}
        best = min(trials, key=trials.__getitem__)
        if trials[best] > (1.0 - min_gain) * current:
            rejected = (joints[best[0]], best[1], current / start, trials[best] / start)
            break
        steps.append((joints[best[0]], best[1], current / start, trials[best] / start))
        chosen += remaining.pop(best)
        current = trials[best]
    picked = {joints[j]: [t for (jj, t) in groups if jj == j and (jj, t) not in remaining]
              for j in range(len(joints))}  # fmt: skip
    terms = JointTerms.per_joint(joints, picked, prismatic=full.prismatic)
    if terms.needs_load:
        assert full.load_reference is not None  # given to `full` above
        terms = terms.with_load_reference(full.load_reference)
    return TermSelection(
        terms=terms,
        steps=tuple(steps),
        not_separable=not_separable,
        rejected=rejected,
        criterion=(
            f"weighted torque error on each of {folds} blocks of time, fitted on the others, "
            "relative to the rigid body alone"
        ),
    )
