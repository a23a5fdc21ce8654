r"""The closed loop's fixed-step RK4, written as matrix products on one work vector.

:class:`Integrator` advances the PD loop of :mod:`dynid.simulation.simulator` along one of two
paths:

- :meth:`Integrator.run`, the general path: either controller mode, gravity feed-forward, every
  joint term (:class:`~dynid.dynamics.terms.StateTerms`, the load-dependent ones by fixed-point
  passes), any number of RK4 steps per sample.
- :meth:`Integrator.run_span`, for the continuous PD law without feed-forward and with no joint
  term but viscous friction (the default case): each RK4 step spans N ≥ 1 samples, in one
  inlined loop; the samples inside a step come from quintic Hermite interpolation, each with its
  own ABA acceleration (N + 3 ABA calls per N samples instead of 4N). It serves the real-time
  factor users see, ``dynid simulate --urdf arm4 --duration 20`` as a whole command (promised
  ≥ 20×; ``benchmarks/simulate.py``): on the shared 2-core machine 34× best with it, 25× with
  the general path at one step per sample, which falls below 20× once the machine is loaded.
  It also makes ``--samples-per-step`` and the library's 100–200× for arm4 and UR5, and with
  N = 1 it is the loop of one RK4 step per sample (``dynid paper``'s simulations).
"""

from __future__ import annotations

from collections.abc import Callable
from itertools import pairwise
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from dynid.dynamics.rigid import LOAD_PASSES, LOAD_TOLERANCE
from dynid.dynamics.terms import LOAD_TERMS, StateTerms

if TYPE_CHECKING:
    from dynid.dynamics.terms import JointTerms

__all__ = ["Integrator", "span_steps"]

# Samples between two divergence checks (a vectorised check of the block just logged).
_CHECK_EVERY = 200


def span_steps(
    steps: int, span: int, dt: float, kinks: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """First sample and length (in samples) of every RK4 step of ``span`` samples.

    Steps of ``span`` samples from sample 0 (the last one shorter if ``span`` does not divide
    ``steps``); a step with a kink of the set-point strictly inside is split into steps of one
    sample, where RK4 is as accurate as with one step per sample.
    """
    starts = np.arange(0, steps, span)
    lengths = np.minimum(span, steps - starts)
    kinks = np.sort(np.asarray(kinks, dtype=float).ravel())
    first = np.searchsorted(kinks, starts * dt, side="right")
    last = np.searchsorted(kinks, (starts + lengths) * dt, side="left")
    split = (last > first) & (lengths > 1)
    if split.any():
        starts = np.concatenate(
            [
                starts[~split],
                *(s + np.arange(n) for s, n in zip(starts[split], lengths[split], strict=True)),
            ]
        )
        lengths = np.concatenate([lengths[~split], np.ones(int(lengths[split].sum()), int)])
        order = np.argsort(starts, kind="stable")
        starts, lengths = starts[order], lengths[order]
    return starts, lengths


class Integrator:
    r"""Fixed-step RK4 of the closed loop, written as matrix products on one work vector.

    The Python loop is the cost (Pinocchio's ABA takes ~1.5 µs), so each RK4 stage is one matrix
    product, one ``aba`` call and one slice assignment. The work vector is
    ``z = [q, q̇, a1, a2, a3, a4, b0, b½, b1]`` (9n): the state, the four stage accelerations and
    the set-point term :math:`K_p\varphi_r` at t, t + h/2, t + h. Every RK4 stage state is linear
    in z — for stage 3, e.g., :math:`q_3 = q + \tfrac h2 \dot q + \tfrac{h^2}{4} a_1`,
    :math:`\dot q_3 = \dot q + \tfrac h2 a_2` — and so is the PD torque net of viscous friction,
    :math:`b - K_p q_s - (K_d + f_v)\dot q_s`; one (3n × 9n) matrix per stage gives
    [q_s, q̇_s, τ_s], and one (2n × 9n) matrix the RK4 update
    :math:`q' = q + h\dot q + \tfrac{h^2}{6}(a_1 + a_2 + a_3)`,
    :math:`\dot q' = \dot q + \tfrac h6 (a_1 + 2a_2 + 2a_3 + a_4)`.

    With a held torque (``held``, the discrete controller) the b slot holds that motor torque
    instead, and the stage torque is that torque minus viscous friction. Gravity feed-forward and
    the other joint terms are added to the stage torque outside the matrix product (they are
    nonlinear).
    """

    def __init__(
        self,
        model: pin.Model,
        data: pin.Data,
        h: float,
        kp: np.ndarray,
        kd: np.ndarray,
        fv: np.ndarray,
        terms: JointTerms,
        *,
        gravity_feedforward: bool = False,
        held: bool = False,
    ) -> None:
        """The loop of one robot model under PD gains, with RK4 steps of ``h`` [s].

        Args:
            model: Pinocchio model (armature included).
            data: a ``Data`` of ``model``.
            h: length of one RK4 step of :meth:`run` [s] (Δ / substeps).
            kp: proportional gains (n,) [N·m/rad].
            kd: derivative gains (n,) [N·m·s/rad].
            fv: viscous friction (n,) [N·m·s/rad], folded into the linear update.
            terms: the joint terms; those other than viscous friction and armature are added to
                the stage torque.
            gravity_feedforward: add g(q) to the PD torque.
            held: the torque is computed at each sample and held over the period.
        """
        n = kp.size
        self.model, self.data, self.n, self.h = model, data, n, h
        self.discrete = bool(held)
        self.gff = bool(gravity_feedforward)
        self.rest = StateTerms(terms, exclude=("armature", "viscous", *LOAD_TERMS))
        self.loaded = StateTerms(terms, only=LOAD_TERMS)
        self.nonlinear = bool(self.rest) or bool(self.loaded)
        self.armature = np.asarray(model.armature, dtype=float)
        # The last stage's acceleration and rigid-body torque (the load terms' iteration).
        self._acc = np.zeros(n)
        self._load: np.ndarray | None = None
        self.kp, self.kd, self.fv = kp, kd, fv
        self.stages, self.update = self._matrices(h, kp, kd, fv)
        self.hold = np.hstack([np.diag(kp), np.diag(kd)])  # discrete: u = b - [K_p, K_d] x
        self._y = np.empty(3 * n)  # [q_s, q̇_s, τ_s] of the current stage

    @property
    def spans(self) -> bool:
        """Whether :meth:`run_span` applies: continuous PD, no feed-forward, no nonlinear term."""
        return not (self.discrete or self.gff or self.nonlinear)

    def _matrices(
        self, h: float, kp: np.ndarray, kd: np.ndarray, fv: np.ndarray
    ) -> tuple[list[np.ndarray], np.ndarray]:
        """The four (3n × 9n) stage matrices and the (2n × 9n) update of one RK4 step of h."""
        n = self.n
        eye = np.eye(n)
        zero = np.zeros((n, n))

        def row(*blocks: float) -> np.ndarray:
            # One block row of coefficients c_i * I over the 9 slots of z.
            return np.hstack([c * eye if c else zero for c in blocks])

        h2 = 0.5 * h
        # Rows of the stage states in z; the last entry of each tuple picks the b slot.
        states = [
            ((1, 0, 0, 0, 0, 0), (0, 1, 0, 0, 0, 0), 6),
            ((1, h2, 0, 0, 0, 0), (0, 1, h2, 0, 0, 0), 7),
            ((1, h2, h * h / 4, 0, 0, 0), (0, 1, 0, h2, 0, 0), 7),
            ((1, h, 0, h * h / 2, 0, 0), (0, 1, 0, 0, h, 0), 8),
        ]
        kpm = np.diag(kp)
        kdm = np.diag(fv) if self.discrete else np.diag(kd + fv)
        stages = []
        for qrow, vrow, slot in states:
            cq = row(*qrow, 0, 0, 0)
            cv = row(*vrow, 0, 0, 0)
            cb = np.zeros((n, 9 * n))
            cb[:, n * (6 if self.discrete else slot) : n * (7 if self.discrete else slot + 1)] = eye
            tau = cb - (zero if self.discrete else kpm) @ cq - kdm @ cv
            stages.append(np.vstack([cq, cv, tau]))
        update = np.vstack(
            [
                row(1, h, h * h / 6, h * h / 6, h * h / 6, 0, 0, 0, 0),
                row(0, 1, h / 6, h / 3, h / 3, h / 6, 0, 0, 0),
            ]
        )
        return stages, update

    def run(
        self,
        x0: np.ndarray,
        b: np.ndarray,
        steps: int,
        substeps: int,
        zlog: np.ndarray,
        check: Callable[[int, int], None],
    ) -> None:
        """Integrate ``steps`` samples from x0; row k of ``zlog`` gets z at the start of sample k.

        Args:
            x0: initial state [q, q̇] (2n,).
            b: K_p φ_r on the half-step grid (continuous) or at the samples (discrete), (·, n).
            steps: number of samples to advance.
            substeps: RK4 steps per sample.
            zlog: output, (steps + 1, 9n).
            check: ``check(k0, k1)`` raises on divergence in rows k0..k1-1 of ``zlog``.
        """
        n = self.n
        n2 = 2 * n
        z = np.zeros(9 * n)
        z[:n2] = x0
        if self.discrete:
            bz = np.empty((0, 0))  # unused: inputs are held from b
        else:
            # b at t, t + h/2, t + h for every internal step i: rows 2i, 2i+1, 2i+2.
            bz = np.hstack([b[:-1:2], b[1::2], b[2::2]])
        last = 0
        for k in range(steps):
            for s in range(substeps):
                if self.discrete:
                    if s == 0:
                        z[6 * n : 7 * n] = self._held(z, b[k])
                else:
                    z[6 * n :] = bz[k * substeps + s]
                self._stages(z)
                if s == 0:
                    zlog[k] = z
                z[:n2] = self.update @ z
            if k - last >= _CHECK_EVERY:
                check(last, k + 1)
                last = k + 1
        # Last sample: its acceleration is stage 1 of the step that would follow.
        if self.discrete:
            z[6 * n : 7 * n] = self._held(z, b[steps])
        else:
            z[6 * n : 7 * n] = b[-1]
        self._stages(z, only_first=True)
        zlog[steps] = z
        check(last, steps + 1)

    def _run_strided(
        self,
        z: np.ndarray,
        bz: np.ndarray,
        steps: int,
        zlog: np.ndarray,
        check: Callable[[int, int], None],
        stride: int,
        matrices: tuple[list[np.ndarray], np.ndarray],
    ) -> None:
        """``steps`` RK4 steps of ``stride`` samples each, inlined (the loop of :meth:`run_span`).

        The same computation as one step of :meth:`run` without the nonlinear terms, with local
        names and precomputed slices: the Python overhead per RK4 stage is what limits the
        real-time factor. The work vectors are rows 0, stride, 2·stride, ... of ``zlog`` (the
        rows between them are left as they are); ``matrices`` are those of a step of
        ``stride`` samples.
        """
        n = self.n
        aba, model, data = pin.aba, self.model, self.data
        stages, update = matrices
        # Bound ndarray.dot: no __array_function__ dispatch per call.
        dot1, dot2, dot3, dot4 = (w.dot for w in stages)
        advance = update.dot
        # Stage products go into one buffer whose q, q̇, τ views are made once.
        y = np.empty(3 * n)
        yq, yv, yt = y[:n], y[n : 2 * n], y[2 * n :]
        s1, s2, s3, s4 = (slice((2 + i) * n, (3 + i) * n) for i in range(4))
        sx, sb = slice(0, 2 * n), slice(6 * n, 9 * n)
        rows = zlog[: steps * stride + 1 : stride]
        # Row k of rows is the work vector of step k: its set-point slots are filled beforehand
        # and the RK4 update writes the next state straight into row k + 1.
        rows[:steps, sb] = bz[:steps]
        rows[0, sx] = z[sx]
        # The stage products read every slot of the row, the accelerations not computed yet with
        # coefficient 0: they must hold numbers (0 · NaN left in reused memory is NaN).
        rows[:steps, sx.stop : sb.start] = 0.0
        last = 0
        for k, zk, x_next in zip(range(steps), rows[:steps], rows[1:, sx], strict=True):
            dot1(zk, y)
            zk[s1] = aba(model, data, yq, yv, yt)
            dot2(zk, y)
            zk[s2] = aba(model, data, yq, yv, yt)
            dot3(zk, y)
            zk[s3] = aba(model, data, yq, yv, yt)
            dot4(zk, y)
            zk[s4] = aba(model, data, yq, yv, yt)
            advance(zk, x_next)
            if k - last >= _CHECK_EVERY:
                check(last * stride, (k + 1) * stride)
                last = k + 1
        check(last * stride, steps * stride)
        z[sx] = rows[steps, sx]

    def run_span(
        self,
        x0: np.ndarray,
        b: np.ndarray,
        bmid: np.ndarray,
        starts: np.ndarray,
        lengths: np.ndarray,
        zlog: np.ndarray,
        check: Callable[[int, int], None],
    ) -> None:
        r"""Integrate from x0 with RK4 steps spanning one or more samples each.

        Only where :attr:`spans` (continuous PD, no feed-forward, no joint term but viscous
        friction; :attr:`h` is the sampling period Δ). RK4 step i goes from sample ``starts[i]`` to
        ``starts[i] + lengths[i]`` (H = lengths[i]·Δ; consecutive, from sample 0). The state of
        each sample inside a step is the quintic Hermite interpolant of q, q̇, q̈ at both ends
        of the step (q̈ at the end is stage 1 of the next step); its acceleration is one more
        ABA at that state, so every logged row holds ``q̈ = ABA(q, q̇, τ)`` with the PD torque
        τ of the sample, as in :meth:`run`.

        Args:
            x0: initial state [q, q̇] (2n,).
            b: K_p φ_r at the samples, (samples, n).
            bmid: K_p φ_r at the middle of each RK4 step, (len(starts), n).
            starts: first sample of each RK4 step (:func:`span_steps`).
            lengths: samples spanned by each RK4 step.
            zlog: output, (samples, 9n); rows of the samples inside a step hold only
                [q, q̇, q̈] and (slot 6) K_p φ_r.
            check: ``check(k0, k1)`` raises on divergence in rows k0..k1-1 of ``zlog``.
        """
        n = self.n
        steps = int(starts[-1] + lengths[-1])
        # Rows inside a step are filled last; the divergence checks read them before (as zeros).
        zlog[:] = 0.0
        z = np.zeros(9 * n)
        z[: 2 * n] = x0
        bz = np.hstack([b[starts], bmid, b[starts + lengths]])
        kp, kd, fv = self.kp, self.kd, self.fv
        matrices = {}
        # Runs of consecutive steps of equal length: one strided loop each.
        cuts = np.concatenate([[0], np.flatnonzero(np.diff(lengths)) + 1, [starts.size]])
        runs = [(int(starts[i]), int(lengths[i]), i, int(j - i)) for i, j in pairwise(cuts)]
        for first, length, i, count in runs:
            if length not in matrices:
                matrices[length] = self._matrices(length * self.h, kp, kd, fv)

            def shifted(k0: int, k1: int, off: int = first) -> None:
                check(off + k0, off + k1)

            self._run_strided(
                z, bz[i : i + count], count, zlog[first:], shifted, length, matrices[length]
            )
        # Last sample: its acceleration is stage 1 of the step that would follow.
        z[6 * n : 7 * n] = b[steps]
        self._stages(z, only_first=True)
        zlog[steps] = z
        inside = [
            self._interpolate(zlog, first, length, count)
            for first, length, _, count in runs
            if length > 1
        ]
        if inside:
            rows = np.concatenate(inside)
            q, v = zlog[rows, :n], zlog[rows, n : 2 * n]
            tau = b[rows] - kp * q - (kd + fv) * v  # net of viscous friction, as in the stages
            model, data = self.model, self.data
            zlog[rows, 2 * n : 3 * n] = [
                pin.aba(model, data, *x) for x in zip(q, v, tau, strict=True)
            ]
            zlog[rows, 6 * n : 7 * n] = b[rows]
        check(0, steps + 1)

    def _interpolate(self, zlog: np.ndarray, first: int, span: int, count: int) -> np.ndarray:
        """Fill q, q̇ of the samples inside ``count`` RK4 steps of ``span`` samples from ``first``.

        Quintic Hermite interpolation on each step [t_0, t_0 + H] from q, H q̇, H² q̈ at both
        ends (exact for quintic motions; error O(H⁶)). Returns the rows filled.
        """
        n = self.n
        H = span * self.h
        stop = first + span * count
        # The step ends are every span-th row: strided views, no gathers.
        z0, z1 = zlog[first:stop:span], zlog[first + span : stop + 1 : span]
        data = [
            z0[:, :n],
            H * z0[:, n : 2 * n],
            H * H * z0[:, 2 * n : 3 * n],
            z1[:, :n],
            H * z1[:, n : 2 * n],
            H * H * z1[:, 2 * n : 3 * n],
        ]
        filled = []
        for j in range(1, span):
            s = j / span
            s2, s3, s4, s5 = s * s, s**3, s**4, s**5
            # Basis weights of q0, H q̇0, H² q̈0, q1, H q̇1, H² q̈1 for q(s) and dq/ds.
            wq = (
                1 - 10 * s3 + 15 * s4 - 6 * s5,
                s - 6 * s3 + 8 * s4 - 3 * s5,
                (s2 - 3 * s3 + 3 * s4 - s5) / 2,
                10 * s3 - 15 * s4 + 6 * s5,
                -4 * s3 + 7 * s4 - 3 * s5,
                (s3 - 2 * s4 + s5) / 2,
            )
            wv = (
                -30 * s2 + 60 * s3 - 30 * s4,
                1 - 18 * s2 + 32 * s3 - 15 * s4,
                (2 * s - 9 * s2 + 12 * s3 - 5 * s4) / 2,
                30 * s2 - 60 * s3 + 30 * s4,
                -12 * s2 + 28 * s3 - 15 * s4,
                (3 * s2 - 8 * s3 + 5 * s4) / 2,
            )
            rows = zlog[first + j : stop : span]
            rows[:, :n] = sum(w * d for w, d in zip(wq, data, strict=True))
            rows[:, n : 2 * n] = sum(w * d for w, d in zip(wv, data, strict=True)) / H
            filled.append(np.arange(first + j, stop, span))
        return np.concatenate(filled)

    def _held(self, z: np.ndarray, b: np.ndarray) -> np.ndarray:
        u = b - self.hold @ z[: 2 * self.n]
        if self.gff:
            u = u + pin.computeGeneralizedGravity(self.model, self.data, z[: self.n])
        return u

    def _stages(self, z: np.ndarray, only_first: bool = False) -> None:
        """The four RK4 stages of one step (or only the first), accelerations written into z."""
        n, aba, model, data = self.n, pin.aba, self.model, self.data
        y = self._y
        yq, yv, yt = y[:n], y[n : 2 * n], y[2 * n :]
        for i, w in enumerate(self.stages[:1] if only_first else self.stages):
            np.dot(w, z, y)
            u = yt
            if self.gff and not self.discrete:
                u = u + pin.computeGeneralizedGravity(model, data, yq)
            if self.loaded:
                z[(2 + i) * n : (3 + i) * n] = self._loaded(yq, yv, u)
                continue
            if self.rest:
                u = u - self.rest(yv)
            z[(2 + i) * n : (3 + i) * n] = aba(model, data, yq, yv, u)

    def _loaded(self, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> np.ndarray:
        """ABA with load-dependent friction: fixed-point passes on the rigid-body torque.

        The same iteration as :func:`dynid.dynamics.rigid.forward_dynamics` on one state.
        """
        aba, model, data = pin.aba, self.model, self.data
        base = u - self.rest(v) if self.rest else u
        # Start from the previous stage's solution: a few passes then reach the tolerance.
        a, load = self._acc, base if self._load is None else self._load
        for _ in range(LOAD_PASSES):
            net = base - self.loaded(v, None, load)
            before = a
            a = aba(model, data, q, v, net)
            load = net - self.armature * a
            if np.max(np.abs(a - before)) <= LOAD_TOLERANCE * (1.0 + np.max(np.abs(a))):
                break
        self._acc, self._load = a, load
        return a
