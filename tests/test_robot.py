"""Robot loading: bundled model, example-robot-data names, refusals."""

import numpy as np
import pinocchio as pin
import pytest

from dynid import load_robot
from dynid.exceptions import ModelError


def test_bundled_arm4_loads_with_four_revolute_joints():
    robot = load_robot("arm4")
    assert robot.joint_names == ("joint1", "joint2", "joint3", "joint4")
    assert robot.nq == 4
    assert np.all(robot.effort_limit > 0)


def test_example_robot_data_name_loads_ur5():
    robot = load_robot("ur5")
    assert robot.nq == 6
    assert robot.model_path is not None and robot.model_path.is_file()


def test_locked_fingers_are_removed_from_panda():
    robot = load_robot("panda", lock={"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0})
    assert robot.nq == 7
    assert "panda_finger_joint1" not in robot.joint_names


def test_floating_base_name_is_refused():
    with pytest.raises(ModelError, match="floating base"):
        load_robot("so100")


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(ModelError, match="no such URDF"):
        load_robot(tmp_path / "absent.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    with pytest.raises(ModelError, match="not a valid URDF"):
        load_robot(bad)


def test_free_flyer_model_is_refused():
    from dynid.model.robot import robot_from_model

    model = pin.buildModelFromUrdf(str(load_robot("arm4").model_path), pin.JointModelFreeFlyer())
    with pytest.raises(ModelError, match="floating base"):
        robot_from_model(model)


def test_joint_vector_takes_scalars_sequences_and_mappings():
    from dynid.exceptions import InputError, JointMismatchError

    robot = load_robot("arm4")
    np.testing.assert_array_equal(robot.joint_vector(2.0, "kp"), [2.0] * 4)
    np.testing.assert_array_equal(robot.joint_vector([1, 2, 3, 4], "kp"), [1.0, 2, 3, 4])
    np.testing.assert_array_equal(
        robot.joint_vector({"joint3": 7.0}, "kp", default=[1, 2, 3, 4]), [1.0, 2, 7, 4]
    )
    np.testing.assert_array_equal(
        robot.joint_vector({"joint3": 7.0}, "kp", default=0.5), [0.5, 0.5, 7, 0.5]
    )
    with pytest.raises(JointMismatchError, match="kp: robot has no joint 'wrist'"):
        robot.joint_vector({"wrist": 1.0}, "kp", default=0.0)
    with pytest.raises(InputError, match="kp: no value for joints joint1, joint2, joint4"):
        robot.joint_vector({"joint3": 1.0}, "kp")
    with pytest.raises(InputError, match=r"kp has shape \(3,\); give a scalar, 4 values"):
        robot.joint_vector([1, 2, 3], "kp")


def test_models_without_a_dynid_extension_load_the_same_either_way():
    full, plain = load_robot("arm4"), load_robot("arm4", extensions=False)
    assert full.provenance == {} and plain.provenance == {}
    assert full.joint_terms is None and full.terms.value_of() == plain.terms.value_of()
    for j in range(full.model.njoints):
        assert np.array_equal(
            full.model.inertias[j].toDynamicParameters(),
            plain.model.inertias[j].toDynamicParameters(),
        )
