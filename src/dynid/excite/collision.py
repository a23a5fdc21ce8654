r"""Collision checks of a design: self-collision, a floor plane and box obstacles.

The robot's collision geometry is read from its model file (``pin.buildGeomFromUrdf(...,
pin.COLLISION)``) and every mesh is replaced by its **convex hull** (coal/qhull): a hull contains
its mesh, so a configuration whose hulls are apart is collision-free, and GJK on hulls was ~100×
faster than mesh against mesh here (60 µs against 4.5 ms per UR5 configuration). The environment
is a floor (a half-space z ≤ Z of the base frame) and boxes given by centre and size, attached to
the world.

Pairs checked: every pair of robot geometries except those on the same joint or on joints that
are parent and child (adjacent links touch at their joint by construction; their hulls always
overlap), and every robot geometry against every obstacle (the floor: except the geometries fixed
to the world, i.e. the base standing on it). A robot pair already in contact at the reference pose
(the start pose, else the centre of the box) is excluded and named in a note: it is part of the
robot's build, not of the motion. An obstacle touching the robot at the reference pose is an error.

**Dense check.** Contact is tested with a security margin m (default 2 cm) on a time grid whose
step keeps every point of the robot within m/2 of where it was at the previous sample:
:math:`\Delta t \le (m/2) / \max_t \sum_j R_j |\dot q_j(t)|`, with R_j a bound of the distance
from joint j's axis of any geometry point it moves (the offsets of the joints after it and the
largest hull radius).
Two bodies then cannot close a gap of m between samples, so no contact happens in between.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import coal
import numpy as np
import pinocchio as pin

from dynid.exceptions import ConstraintError, InputError

if TYPE_CHECKING:
    from dynid.model.robot import Robot

__all__ = [
    "DEFAULT_COLLISION_MARGIN",
    "Box",
    "CollisionChecker",
    "CollisionReport",
    "Environment",
    "dense_times",
    "parse_box",
]

#: Security margin of the collision checks [m].
DEFAULT_COLLISION_MARGIN = 0.02


@dataclass(frozen=True)
class Box:
    """A box obstacle, axis-aligned in the base frame.

    Attributes:
        center: its centre (3,) [m].
        size: its edge lengths (3,) [m].
    """

    center: tuple[float, float, float]
    size: tuple[float, float, float]

    def describe(self) -> str:
        """``x,y,z,sx,sy,sz`` as given."""
        return ",".join(f"{v:g}" for v in (*self.center, *self.size))


def parse_box(text: str) -> Box:
    """A :class:`Box` from ``"x,y,z,sx,sy,sz"`` (centre and size in the base frame [m]).

    Raises:
        InputError: not six finite numbers, or a size that is not positive.
    """
    parts = [p.strip() for p in str(text).split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 6 or not all(np.isfinite(values)):
        raise InputError(
            f"obstacle {text!r}: expected six numbers x,y,z,sx,sy,sz (centre and size of a box "
            "in the base frame [m])"
        )
    if min(values[3:]) <= 0:
        raise InputError(f"obstacle {text!r}: the sizes sx,sy,sz must be > 0 [m]")
    return Box(center=(values[0], values[1], values[2]), size=(values[3], values[4], values[5]))


@dataclass(frozen=True)
class Environment:
    """What the robot must not touch: itself, a floor, box obstacles.

    An environment with nothing to check (``self_collision=False`` and neither floor nor
    obstacles) turns the collision checks of a design off.

    Attributes:
        floor: height Z of a floor plane in the base frame [m] (the half-space z ≤ Z is solid);
            ``None``: no floor.
        obstacles: box obstacles.
        margin: security margin of every check [m].
        self_collision: whether robot pairs are checked.
    """

    floor: float | None = None
    obstacles: tuple[Box, ...] = ()
    margin: float = DEFAULT_COLLISION_MARGIN
    self_collision: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        if self.floor is not None and not np.isfinite(self.floor):
            raise InputError(f"floor height must be finite [m], got {self.floor}")
        if not (np.isfinite(self.margin) and self.margin >= 0):
            raise InputError(f"collision margin must be >= 0 [m], got {self.margin}")

    @property
    def checks_anything(self) -> bool:
        """Whether there is anything to check: self-collision, a floor or an obstacle."""
        return self.self_collision or self.floor is not None or bool(self.obstacles)


@dataclass(frozen=True)
class CollisionReport:
    """The dense collision check of a trajectory.

    Attributes:
        checked: whether anything was checked (``False``: no collision geometry).
        samples: configurations checked over one period.
        step: time step of the check [s].
        margin: security margin [m].
        pairs: number of pairs checked.
        excluded: robot pairs in contact at the reference pose, left out.
        collisions: (time [s], "geometry A – geometry B") of the first contact of each pair
            found (empty: collision-free).
        min_distance: smallest distance between any checked pair over the samples [m]
            (hulls; nan when not computed).
        part: what the collisions are in: ``"excitation"`` or ``"move"`` (from or back to the
            start pose).
    """

    checked: bool
    samples: int
    step: float
    margin: float
    pairs: int
    excluded: tuple[str, ...]
    collisions: tuple[tuple[float, str], ...]
    min_distance: float = float("nan")
    part: str = "excitation"

    @property
    def free(self) -> bool:
        """Whether no contact was found."""
        return not self.collisions

    def summary(self) -> str:
        """One line for the terminal."""
        if not self.checked:
            return "collisions: not checked (no collision geometry)"
        state = (
            "collision-free"
            if self.free
            else f"{len(self.collisions)} pairs in contact, first {self.collisions[0][1]} at "
            f"t = {self.collisions[0][0]:.3f} s"
        )
        return (
            f"collisions: {state} ({self.pairs} pairs of convex hulls, margin "
            f"{self.margin * 100:g} cm, {self.samples} samples every {self.step * 1e3:.2f} ms"
            + (
                f"; smallest distance {self.min_distance * 100:.1f} cm"
                if np.isfinite(self.min_distance)
                else ""
            )
            + ")"
        )

    def to_dict(self) -> dict[str, object]:
        """JSON-friendly."""
        return {
            "checked": self.checked,
            "samples": self.samples,
            "step": self.step,
            "margin": self.margin,
            "pairs": self.pairs,
            "excluded": list(self.excluded),
            "collisions": [list(c) for c in self.collisions],
            "min_distance": None if not np.isfinite(self.min_distance) else self.min_distance,
            "part": self.part,
        }


class _GeometryMissing(Exception):
    """The model file names collision meshes that cannot be read."""


def _collision_model(robot: Robot) -> pin.GeometryModel | None:
    """The robot's collision geometry (locked joints removed), or None when it has none."""
    if robot.model_path is None:
        return None
    if robot.source_format == "mjcf":
        geom = robot.geometry("collision")
    else:
        try:
            geom = robot.geometry("collision")
        except (RuntimeError, ValueError) as err:
            raise _GeometryMissing(
                f"the collision geometry of {robot.model_path} cannot be loaded ({err})"
            ) from err
    return geom if geom.ngeoms else None


def _hull(geometry: coal.CollisionGeometry) -> tuple[object, float]:
    """(the convex hull of a mesh or the shape itself, radius bound about its origin [m])."""
    if isinstance(geometry, coal.BVHModelBase):
        geometry.buildConvexHull(True, "Qt")
        hull = geometry.convex
        pts = np.asarray(hull.points(), dtype=float).reshape(-1, 3)
        return hull, float(np.linalg.norm(pts, axis=1).max())
    geometry.computeLocalAABB()
    lo, hi = np.asarray(geometry.aabb_local.min_), np.asarray(geometry.aabb_local.max_)
    return geometry, float(np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi))))


class CollisionChecker:
    """Collision checks of the robot's configurations against itself and an environment.

    Args:
        robot: the :class:`~dynid.model.robot.Robot` (its model file's collision geometry).
        environment: floor, obstacles, margin.
        reference: the reference pose (n,) [rad]: robot pairs in contact there are excluded,
            an obstacle in contact there is an error.

    Attributes:
        available: whether the robot has collision geometry (without it, or when its meshes
            cannot be read, a note; an error if a floor or obstacles were asked for).
        notes: what the user should know (no geometry, excluded pairs).
        excluded: robot pairs excluded at the reference pose.
        reaches: R_j per joint, a bound of the distance from joint j's axis of any geometry
            point it moves [m].
        reach: the largest R_j [m].

    Raises:
        ConstraintError: an obstacle (or the floor) touches the robot at the reference pose.
    """

    def __init__(self, robot: Robot, environment: Environment, reference: np.ndarray) -> None:
        self.robot, self.environment = robot, environment
        self.notes: list[str] = []
        self.excluded: tuple[str, ...] = ()
        try:
            geom = _collision_model(robot)
            missing = "the robot has no collision geometry"
        except _GeometryMissing as err:
            geom, missing = None, f"{err}; fix the mesh paths"
        self.available = geom is not None
        self.reach = 0.0
        if geom is None:
            if environment.floor is not None or environment.obstacles:
                # The user asked for a floor or obstacles: a trajectory that silently ignores
                # them is worse than none.
                raise ConstraintError(
                    f"{missing}: the floor and obstacles cannot be checked; drop --floor and "
                    "--obstacle, or give a model with <collision> elements"
                )
            self.notes.append(f"{missing}: self-collision is not checked")
            return
        self.reaches = _hulls_and_reaches(robot.model, geom)
        self.reach = float(self.reaches.max())
        self_pairs = _add_pairs(robot.model, geom, environment)
        self.geom = geom
        self.data = self._new_data()
        self._names = [str(geom.geometryObjects[i].name) for i in range(geom.ngeoms)]
        self._exclude_at(np.asarray(reference, dtype=float), self_pairs)
        self.pairs = len(geom.collisionPairs)

    def _new_data(self) -> pin.GeometryData:
        data = self.geom.createData()
        for req in data.collisionRequests:
            req.security_margin = float(self.environment.margin)
        return data

    def _exclude_at(self, reference: np.ndarray, self_pairs: int) -> None:
        """Leave out the robot pairs in contact at the reference pose: they are its build.

        The first ``self_pairs`` pairs are the robot's own; the others, with an obstacle.

        Raises:
            ConstraintError: an obstacle in contact at the reference pose.
        """
        hits = self._hits(reference)
        touching = [k for k in hits if k >= self_pairs]
        if touching:
            k = touching[0]
            raise ConstraintError(
                f"{self._pair_name(k)} are in contact at the start pose (margin "
                f"{self.environment.margin * 100:g} cm): move the obstacle or the start pose "
                "(--start)"
            )
        excluded = [k for k in hits if k < self_pairs]
        if not excluded:
            return
        self.excluded = tuple(self._pair_name(k) for k in excluded)
        self.notes.append(
            "robot pairs already in contact at the start pose, not checked: "
            + "; ".join(self.excluded)
        )
        for k in sorted(excluded, reverse=True):
            self.geom.removeCollisionPair(self.geom.collisionPairs[k])
        self.data = self._new_data()

    def _pair_name(self, k: int) -> str:
        p = self.geom.collisionPairs[k]
        return f"{self._names[p.first]} – {self._names[p.second]}"

    def _hits(self, q: np.ndarray) -> list[int]:
        """Indices of the pairs in contact (within the margin) at configuration q."""
        pin.computeCollisions(self.robot.model, self.robot.data, self.geom, self.data, q, False)
        return [k for k, res in enumerate(self.data.collisionResults) if res.isCollision()]

    def collides(self, q: np.ndarray) -> bool:
        """Whether configuration q (n,) [rad] has any pair in contact (within the margin)."""
        if not self.available or not self.geom.collisionPairs:
            return False
        return bool(
            pin.computeCollisions(self.robot.model, self.robot.data, self.geom, self.data, q, True)
        )

    def first_collision(self, q: np.ndarray) -> int | None:
        """Index of the first configuration of q (K, n) in contact, or None."""
        for k, qk in enumerate(q):
            if self.collides(qk):
                return k
        return None

    def step(self, dq: np.ndarray) -> float:
        """Time step [s] of the dense check of a motion with velocities dq (K, n) [rad/s]."""
        speed = float((np.abs(dq) * self.reaches).sum(axis=1).max()) if dq.size else 0.0
        if speed <= 0 or self.environment.margin <= 0:
            return np.inf
        return 0.5 * self.environment.margin / speed

    def report(
        self, t: np.ndarray, q: np.ndarray, *, distances: bool = True, stride: int = 16
    ) -> CollisionReport:
        """The check of configurations q (K, n) at times t (K,) [s]: every pair's first contact.

        With ``distances``, the smallest distance of the hulls over every ``stride``-th sample
        (a distance costs ~4 contact tests).
        """
        step = float(t[1] - t[0]) if t.size > 1 else 0.0
        if not self.available:
            return CollisionReport(False, 0, step, self.environment.margin, 0, (), ())
        first: dict[int, float] = {}
        least = np.inf
        model, data = self.robot.model, self.robot.data
        for i, (tk, qk) in enumerate(zip(t, q, strict=True)):
            if distances and i % stride == 0:
                pin.computeDistances(model, data, self.geom, self.data, qk)
                d = [r.min_distance for r in self.data.distanceResults]
                if d:
                    least = min(least, float(min(d)))
            if self.collides(qk):  # the fast test first (stops at the first contact)
                for k in self._hits(qk):
                    first.setdefault(k, float(tk))
        collisions = tuple(sorted(((tk, self._pair_name(k)) for k, tk in first.items())))
        return CollisionReport(
            checked=True,
            samples=int(t.size),
            step=step,
            margin=self.environment.margin,
            pairs=self.pairs,
            excluded=self.excluded,
            collisions=collisions,
            min_distance=float(least) if distances else float("nan"),
        )


def _hulls_and_reaches(model: pin.Model, geom: pin.GeometryModel) -> np.ndarray:
    """Replace every geometry by its convex hull; R_j per joint [m] (see :class:`CollisionChecker`).

    R_j bounds the distance from joint j's axis to any point it moves: the offsets of the joints
    after it in its subtree, plus the largest geometry radius.
    """
    radius = 0.0
    for i in range(geom.ngeoms):
        obj = geom.geometryObjects[i]
        obj.geometry, r = _hull(obj.geometry)
        radius = max(radius, r + float(np.linalg.norm(obj.placement.translation)))
    parents = [int(p) for p in model.parents]
    offset = [
        float(np.linalg.norm(model.jointPlacements[j].translation)) for j in range(model.njoints)
    ]
    below = np.zeros(model.njoints)
    for j in range(model.njoints - 1, 0, -1):
        if parents[j] > 0:
            below[parents[j]] += below[j] + offset[j]
    return below[1:] + radius


def _add_pairs(model: pin.Model, geom: pin.GeometryModel, environment: Environment) -> int:
    """Add the environment's objects and every pair to check to ``geom``; the robot pairs first.

    Robot pairs: all but those on the same joint or on joints that are parent and child. Then
    every robot geometry against every obstacle (the floor: except those fixed to the world).

    Returns:
        The number of robot pairs (they come first in ``geom.collisionPairs``).
    """
    robot_ids = list(range(geom.ngeoms))
    parents = [int(p) for p in model.parents]
    joint_of = [int(geom.geometryObjects[i].parentJoint) for i in robot_ids]
    env: list[bool] = []  # per environment object: whether it is the floor
    if environment.floor is not None:
        floor = pin.GeometryObject(
            "floor", 0, 0, pin.SE3.Identity(),
            coal.Halfspace(np.array([0.0, 0.0, 1.0]), float(environment.floor)),
        )  # fmt: skip
        geom.addGeometryObject(floor)
        env.append(True)
    for k, box in enumerate(environment.obstacles):
        obj = pin.GeometryObject(
            f"obstacle {k + 1} ({box.describe()})", 0, 0,
            pin.SE3(np.eye(3), np.asarray(box.center, dtype=float)), coal.Box(*box.size),
        )  # fmt: skip
        geom.addGeometryObject(obj)
        env.append(False)
    pairs: list[tuple[int, int]] = []
    if environment.self_collision:
        for a in robot_ids:
            for b in robot_ids[a + 1 :]:
                ja, jb = joint_of[a], joint_of[b]
                if ja == jb or parents[ja] == jb or parents[jb] == ja:
                    continue
                pairs.append((a, b))
    self_pairs = len(pairs)
    for e, is_floor in enumerate(env):
        for a in robot_ids:
            if is_floor and joint_of[a] == 0:
                continue
            pairs.append((a, len(robot_ids) + e))
    for a, b in pairs:
        geom.addCollisionPair(pin.CollisionPair(a, b))
    return self_pairs


def dense_times(period: float, step: float, least: int = 64) -> np.ndarray:
    """Times of a dense check over one period [s]: at most ``step`` apart, at least ``least``."""
    count = max(least, int(np.ceil(period / step))) if np.isfinite(step) else least
    return period * np.arange(count + 1) / count
