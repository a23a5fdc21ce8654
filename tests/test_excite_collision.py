"""dynid.excite.collision: checks against Pinocchio's own mesh collisions on independent grids."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

import dynid.excite as ex
from dynid import load_robot
from dynid.exceptions import ConstraintError, InputError
from dynid.excite.collision import Box, CollisionChecker, Environment, dense_times, parse_box

FLOOR = -0.1
OBSTACLE = Box((0.45, 0.45, 0.3), (0.2, 0.2, 0.2))


@pytest.fixture(scope="module")
def ur5():
    return load_robot("ur5")


def _mesh_model(robot, checker, floor=None, obstacles=()):
    """The URDF's meshes (not hulls), the checker's pairs by name, floor and boxes: pin's own."""
    geom = pin.buildGeomFromUrdf(
        robot.model, str(robot.model_path), pin.COLLISION, package_dirs=list(robot.package_dirs)
    )
    names = [o.name for o in geom.geometryObjects]
    if floor is not None:
        geom.addGeometryObject(
            pin.GeometryObject("floor", 0, 0, pin.SE3.Identity(),
                               coal.Halfspace(np.array([0.0, 0.0, 1.0]), floor))
        )  # fmt: skip
        names.append("floor")
    for k, box in enumerate(obstacles):
        geom.addGeometryObject(
            pin.GeometryObject(f"box{k}", 0, 0, pin.SE3(np.eye(3), np.array(box.center)),
                               coal.Box(*box.size))
        )  # fmt: skip
        names.append(f"obstacle {k + 1}")
    for p in checker.geom.collisionPairs:
        a, b = checker._names[p.first], checker._names[p.second]
        ia = names.index(a) if a in names else names.index(a.split(" (")[0])
        ib = names.index(b) if b in names else names.index(b.split(" (")[0])
        geom.addCollisionPair(pin.CollisionPair(ia, ib))
    return geom, geom.createData()


def test_hull_check_is_conservative_against_the_meshes(ur5):
    checker = CollisionChecker(ur5, Environment(floor=FLOOR, margin=0.0), np.zeros(6))
    geom, data = _mesh_model(ur5, checker, floor=FLOOR)
    rng = np.random.default_rng(11)
    meshes = hulls = 0
    for q in rng.uniform(-np.pi, np.pi, (150, 6)):
        mesh = pin.computeCollisions(ur5.model, ur5.data, geom, data, q, False)
        hull = checker.collides(q)
        assert hull or not mesh  # every mesh contact is a hull contact
        meshes += mesh
        hulls += hull
    assert 0 < meshes <= hulls < 150


def test_no_point_moves_more_than_half_the_margin_between_samples(ur5):
    checker = CollisionChecker(ur5, Environment(margin=0.02), np.zeros(6))
    sp = ex.random_fourier(
        _like(ur5), np.full(6, 2.0), np.zeros(6), count=1, seed=2, points=200,
        velocity_limit=ur5.velocity_limit,
    )[0]  # fmt: skip
    t = dense_times(10.0, checker.step(sp.velocity(np.linspace(0, 10, 400))))
    q = sp.position(t)
    data = checker.geom.createData()
    points = [np.asarray(o.geometry.points()) if hasattr(o.geometry, "points") else None
              for o in checker.geom.geometryObjects]  # fmt: skip
    worst = 0.0
    for k in range(0, t.size - 1, max(1, t.size // 300)):
        moved = []
        for qq in (q[k], q[k + 1]):
            pin.updateGeometryPlacements(ur5.model, ur5.data, checker.geom, data, qq)
            moved.append([
                (data.oMg[i].rotation @ p.T).T + data.oMg[i].translation
                for i, p in enumerate(points) if p is not None
            ])  # fmt: skip
        worst = max(
            worst, max(np.linalg.norm(a - b, axis=1).max() for a, b in zip(*moved, strict=True))
        )
    assert worst <= 0.01


def _like(robot):
    from dynid.simulation.setpoints import FourierSetpoint

    n = robot.nq
    return FourierSetpoint(np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3)), 2 * np.pi * 0.1,
                           joint_names=robot.joint_names)  # fmt: skip


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_design_avoids_the_floor_an_obstacle_and_itself(ur5):
    res = ex.design_excitation(
        ur5, 10.0, series=ex.Series(harmonics=3),
        search=ex.Search(starts=1, screen=8, max_iterations=25, baseline=4, seed=2),
        environment=Environment(floor=FLOOR, obstacles=(OBSTACLE,)),
        execution=ex.Execution(start=[0.0, -1.57, 1.57, 0.0, 1.57, 0.0]),
    )  # fmt: skip
    assert res.collision is not None and res.collision.free and res.collision.checked
    # Independent check: the meshes themselves, at times of an independent random grid over the
    # whole executed trajectory (moves included), with Pinocchio's computeCollisions.
    checker = CollisionChecker(
        ur5, Environment(floor=FLOOR, obstacles=(OBSTACLE,)), np.array(res.transitions[0].start)
    )
    geom, data = _mesh_model(ur5, checker, floor=FLOOR, obstacles=(OBSTACLE,))
    t, q, _, _ = res.execution(1e-3)
    rng = np.random.default_rng(0)
    for k in rng.choice(t.size, 1500, replace=False):
        assert not pin.computeCollisions(ur5.model, ur5.data, geom, data, q[k], False), t[k]
    # Starts and ends at rest at the given pose.
    np.testing.assert_allclose(q[[0, -1]], [res.transitions[0].start] * 2, atol=1e-12)


def test_an_obstacle_at_the_start_pose_is_refused(ur5):
    with pytest.raises(ConstraintError, match="in contact at the start pose"):
        CollisionChecker(ur5, Environment(obstacles=(Box((0.4, 0, 0.1), (0.2, 0.2, 0.2)),)),
                         np.zeros(6))  # fmt: skip


def test_robot_without_collision_geometry_gets_a_note():
    arm4 = load_robot("arm4")
    checker = CollisionChecker(arm4, Environment(), np.zeros(4))
    assert not checker.available and "no collision geometry" in checker.notes[0]
    assert not checker.collides(np.zeros(4))
    # A floor asked for but impossible to check is refused, not ignored.
    with pytest.raises(ConstraintError, match="the floor and obstacles cannot be checked"):
        CollisionChecker(arm4, Environment(floor=0.0), np.zeros(4))


def test_unreadable_collision_meshes_are_a_note(tmp_path, ur5):
    text = ur5.model_path.read_text()
    broken = tmp_path / "ur5_broken.urdf"
    broken.write_text(text.replace("collision/base.stl", "collision/missing.stl"))
    robot = load_robot(str(broken))
    checker = CollisionChecker(robot, Environment(), np.zeros(6))
    assert not checker.available and "cannot be loaded" in checker.notes[0]


@pytest.mark.parametrize(
    ("text", "message"),
    [("1,2,3", "six numbers"), ("1,2,3,0.1,0,0.1", "must be > 0"), ("a,b,c,d,e,f", "six")],
)
def test_bad_obstacles(text, message):
    with pytest.raises(InputError, match=message):
        parse_box(text)
    assert parse_box("0.5,0,0.2,0.1,0.2,0.3") == Box((0.5, 0.0, 0.2), (0.1, 0.2, 0.3))
