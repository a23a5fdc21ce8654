"""ROS bags (ROS 2 MCAP and sqlite3, ROS 1): JointState messages matched by name, stamps, refusals.

Bags are written in each test with the rosbags writers (never committed).
"""

import hashlib
import shutil

import numpy as np
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from dynid.exceptions import JointMismatchError, LogFormatError
from dynid.logs import Log, ReaderOptions, prepare_logs, read_log, write_log
from dynid.logs.formats.rosbag import JOINT_STATE, _Decoder, read_rosbag, write_rosbag

STORAGES = ("mcap", "sqlite3", "ros1")
NAMES = ("j1", "j2", "j3")


def write_bag(path, messages, storage="mcap", other_topics=()):
    """Write JointState messages: dicts with name, position, effort, velocity, stamp, bag, topic."""
    store = get_typestore(Stores.ROS1_NOETIC if storage == "ros1" else Stores.ROS2_HUMBLE)
    js = store.types[JOINT_STATE]
    header = store.types["std_msgs/msg/Header"]
    time = store.types["builtin_interfaces/msg/Time"]
    if storage == "ros1":
        writer = Writer1(path)
        serialize = store.serialize_ros1
    else:
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        writer = Writer(path, version=9, storage_plugin=plugin)
        serialize = store.serialize_cdr
    with writer:
        conns = {}
        for topic in {m.get("topic", "/joint_states") for m in messages}:
            conns[topic] = writer.add_connection(topic, JOINT_STATE, typestore=store)
        for topic, msgtype in other_topics:
            conns[topic] = writer.add_connection(topic, msgtype, typestore=store)
        for k, m in enumerate(messages):
            stamp = time(sec=int(m["stamp"] // 10**9), nanosec=int(m["stamp"] % 10**9))
            hdr = (
                header(seq=k, stamp=stamp, frame_id="")
                if storage == "ros1"
                else header(stamp=stamp, frame_id="")
            )
            msg = js(
                header=hdr,
                name=list(m["name"]),
                position=np.asarray(m.get("position", []), dtype=float),
                velocity=np.asarray(m.get("velocity", []), dtype=float),
                effort=np.asarray(m.get("effort", []), dtype=float),
            )
            writer.write(
                conns[m.get("topic", "/joint_states")], int(m["bag"]), serialize(msg, JOINT_STATE)
            )
    return path


def bag_path(tmp_path, storage, name="bag"):
    return tmp_path / (f"{name}.bag" if storage == "ros1" else name)


def signals(k):
    t = 1e-3 * k
    q = np.array([np.sin(t), np.cos(t), t])
    return q, 10 * q, np.array([np.cos(t), -np.sin(t), 1.0])


def shuffled_messages(n=40, start=1_700_000_000 * 10**9):
    """Messages whose joint order changes and that carry an extra joint now and then."""
    rng = np.random.default_rng(3)
    out = []
    for k in range(n):
        q, tau, dq = signals(k)
        order = rng.permutation(3)
        names = [NAMES[i] for i in order]
        pos, eff, vel = list(q[order]), list(tau[order]), list(dq[order])
        if k % 7 == 3:
            names.append("camera_pan")
            pos.append(9.0)
            eff.append(9.0)
            vel.append(9.0)
        ns = start + k * 1_000_000
        out.append(dict(name=names, position=pos, effort=eff, velocity=vel, stamp=ns, bag=ns + 137))
    return out


def digest_tree(path):
    h = hashlib.sha256()
    files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    for f in files:
        h.update(f.read_bytes())
    return h.hexdigest()


@pytest.mark.parametrize("storage", STORAGES)
def test_joints_matched_by_name_in_every_message(tmp_path, storage):
    path = write_bag(bag_path(tmp_path, storage), shuffled_messages(), storage)
    before = digest_tree(path)
    log = read_log(path, joints=NAMES)
    assert log.meta["format"] == ("rosbag1" if storage == "ros1" else "rosbag2")
    assert log.joint_names == NAMES and log.n_samples == 40
    expected = np.array([signals(k)[0] for k in range(40)])
    np.testing.assert_array_equal(log.q, expected)
    np.testing.assert_array_equal(log.tau, 10 * expected)
    np.testing.assert_array_equal(log.dq, np.array([signals(k)[2] for k in range(40)]))
    # Header stamps, counted from the first one; exact in integer nanoseconds.
    np.testing.assert_allclose(log.t, 1e-3 * np.arange(40), rtol=0, atol=1e-12)
    assert log.meta["stamps"] == "header" and log.meta["t0_ns"] == 1_700_000_000 * 10**9
    assert digest_tree(path) == before


def test_default_joint_set_is_the_most_frequent_one(tmp_path):
    msgs = shuffled_messages()
    gripper = [
        dict(
            name=["finger"],
            position=[0.01],
            effort=[1.0],
            stamp=m["stamp"] + 500_000,
            bag=m["bag"] + 500_000,
        )
        for m in msgs[::10]
    ]
    path = write_bag(tmp_path / "bag", sorted(msgs + gripper, key=lambda m: m["bag"]))
    log = read_log(path)
    assert set(log.joint_names) == set(NAMES)
    # The arm's name set wins; messages that also name camera_pan still hold every arm joint.
    assert log.n_samples == 40
    assert any("finger" in n and "another publisher" in n for n in log.meta["notes"])
    assert any("4 messages without all joints" in n for n in log.meta["notes"])


def test_messages_without_effort_or_position_are_skipped_and_velocity_dropped(tmp_path):
    msgs = []
    for k in range(30):
        q, tau, dq = signals(k)
        m = dict(
            name=NAMES,
            position=q,
            effort=tau,
            velocity=dq,
            stamp=(k + 1) * 10**6,
            bag=(k + 1) * 10**6,
        )
        if k in (5, 6):
            m["effort"] = []
        if k == 9:
            m["position"] = []
        if k == 12:
            m["velocity"] = []
        msgs.append(m)
    log = read_log(write_bag(tmp_path / "bag", msgs, "sqlite3"))
    assert log.n_samples == 27
    assert log.dq is None
    notes = " | ".join(log.meta["notes"])
    assert "2 messages without efforts" in notes and "1 messages without positions" in notes
    assert "velocities dropped" in notes
    assert log.meta["skipped"] == {"without efforts": 2, "without positions": 1}
    # The skipped samples leave a longer step, which the timing step later treats as a gap.
    assert np.isclose(np.diff(log.t).max(), 3e-3)


@pytest.mark.parametrize("storage", ("mcap", "ros1"))
def test_zero_header_stamps_fall_back_to_bag_time(tmp_path, storage):
    msgs = shuffled_messages(10)
    for m in msgs:
        m["stamp"] = 0
    path = write_bag(bag_path(tmp_path, storage), msgs, storage)
    log = read_log(path, joints=NAMES)
    assert log.meta["stamps"] == "bag"
    assert any("no header stamp" in n for n in log.meta["notes"])
    np.testing.assert_allclose(log.t, 1e-3 * np.arange(10), atol=1e-12)
    with pytest.raises(LogFormatError, match="zero header stamp; use stamps='bag'"):
        read_log(path, joints=NAMES, stamps="header")
    np.testing.assert_array_equal(read_log(path, joints=NAMES, stamps="bag").t, log.t)


def test_topic_selection_and_refusals(tmp_path):
    msgs = shuffled_messages(5)
    for m in msgs:
        m["topic"] = "/arm/joint_states"
    path = write_bag(
        tmp_path / "bag", msgs, other_topics=[("/joint_states_str", "std_msgs/msg/String")]
    )
    with pytest.raises(
        LogFormatError,
        match=r"no topic /joint_states \(JointState topics in the bag: /arm/joint_states\)",
    ) as info:
        read_log(path)
    assert str(info.value).startswith(str(path))
    assert (
        read_log(path, topic="/arm/joint_states", joints=NAMES).meta["topic"] == "/arm/joint_states"
    )
    assert read_log(path, topic=None, joints=NAMES).n_samples == 5
    with pytest.raises(
        LogFormatError, match="carries std_msgs/msg/String, not sensor_msgs/msg/JointState"
    ):
        read_log(path, topic="/joint_states_str")


def test_malformed_messages(tmp_path):
    base = dict(stamp=10**6, bag=10**6)
    cases = {
        "dup": (
            [dict(base, name=["a", "a"], position=[1, 2], effort=[1, 2])],
            JointMismatchError,
            r"names joint a twice",
        ),
        "length": (
            [dict(base, name=["a", "b"], position=[1], effort=[1, 2])],
            LogFormatError,
            r"2 names but 1 position values",
        ),
        "nan": (
            [
                dict(base, name=["a"], position=[0.0], effort=[1.0]),
                dict(stamp=2 * 10**6, bag=2 * 10**6, name=["a"], position=[np.nan], effort=[1.0]),
            ],
            LogFormatError,
            r"message 1 \(bag time 0.001000 s\), column position\[a\]: NaN",
        ),
        "backwards": (
            [
                dict(stamp=5 * 10**6, bag=10**6, name=["a"], position=[0], effort=[0]),
                dict(stamp=4 * 10**6, bag=2 * 10**6, name=["a"], position=[0], effort=[0]),
            ],
            LogFormatError,
            r"message 1 .*time goes backwards",
        ),
        "duplicate_stamp": (
            [
                dict(stamp=5 * 10**6, bag=10**6, name=["a"], position=[0], effort=[0]),
                dict(stamp=5 * 10**6, bag=2 * 10**6, name=["a"], position=[0], effort=[0]),
            ],
            LogFormatError,
            r"message 1 .*repeats",
        ),
        "no_effort_at_all": (
            [dict(base, name=["a"], position=[0.0])],
            LogFormatError,
            r"no message .* has positions and efforts",
        ),
    }
    for name, (msgs, error, pattern) in cases.items():
        path = write_bag(tmp_path / name, msgs)
        with pytest.raises(error, match=pattern) as info:
            read_log(path)
        assert str(info.value).startswith(str(path)), name


def test_empty_topic(tmp_path):
    store = get_typestore(Stores.ROS2_HUMBLE)
    path = tmp_path / "empty"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        writer.add_connection("/joint_states", JOINT_STATE, typestore=store)
    with pytest.raises(LogFormatError, match="topic /joint_states has no messages"):
        read_log(path)


def test_bare_storage_files_and_misnamed_bags_are_read_by_content(tmp_path):
    msgs = shuffled_messages(8)
    mcap_dir = write_bag(tmp_path / "m", msgs, "mcap")
    sqlite_dir = write_bag(tmp_path / "s", msgs, "sqlite3")
    ros1 = write_bag(tmp_path / "r.bag", msgs, "ros1")
    misnamed = tmp_path / "recording.dat"
    shutil.copy(ros1, misnamed)
    mcap_misnamed = tmp_path / "recording.log"
    shutil.copy(next(mcap_dir.glob("*.mcap")), mcap_misnamed)
    for path in (
        next(mcap_dir.glob("*.mcap")),
        next(sqlite_dir.glob("*.db3")),
        misnamed,
        mcap_misnamed,
    ):
        log = read_log(path, joints=NAMES)
        np.testing.assert_array_equal(log.q[:, 0], [signals(k)[0][0] for k in range(8)])


@pytest.mark.parametrize("storage", STORAGES)
def test_damaged_bags(tmp_path, storage):
    path = write_bag(bag_path(tmp_path, storage, "good"), shuffled_messages(200), storage)
    file = (
        path if path.is_file() else next(p for p in path.iterdir() if p.suffix in (".mcap", ".db3"))
    )
    data = file.read_bytes()
    file.write_bytes(data[: len(data) // 3])
    with pytest.raises(LogFormatError, match="ROS bag") as info:
        read_log(path, joints=NAMES)
    assert str(info.value).startswith(str(path))


def test_garbage_with_a_bag_suffix_and_a_plain_directory(tmp_path):
    garbage = tmp_path / "x.bag"
    garbage.write_bytes(bytes(np.random.default_rng(0).integers(0, 256, 2048, dtype=np.uint8)))
    with pytest.raises(LogFormatError, match="binary content"):
        read_log(garbage)
    folder = tmp_path / "folder"
    folder.mkdir()
    with pytest.raises(LogFormatError, match=r"without metadata\.yaml"):
        read_log(folder)
    with pytest.raises(LogFormatError, match="no such file"):
        read_rosbag(tmp_path / "absent")


@pytest.mark.parametrize("storage", STORAGES)
def test_write_rosbag_round_trip(tmp_path, storage):
    rng = np.random.default_rng(1)
    k = 25
    log = Log(
        t=np.arange(k) * 2e-3,
        joint_names=NAMES,
        q=rng.normal(size=(k, 3)),
        tau=rng.normal(size=(k, 3)),
        dq=rng.normal(size=(k, 3)),
    )
    path = write_rosbag(log, bag_path(tmp_path, storage), storage=storage, start_ns=5 * 10**9)
    back = read_log(path)
    np.testing.assert_array_equal(back.q, log.q)
    np.testing.assert_array_equal(back.tau, log.tau)
    np.testing.assert_array_equal(back.dq, log.dq)
    np.testing.assert_allclose(back.t, log.t, atol=1e-12)
    assert back.meta["t0_ns"] == 5 * 10**9
    with pytest.raises(LogFormatError, match="exists already"):
        write_rosbag(log, path, storage=storage)
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_a_ros2_bag_of_a_ur_driver_becomes_a_log_in_model_order(tmp_path, storage):
    """A ROS 2 bag as a UR driver's joint_state_broadcaster records it: joints in alphabetical
    order, ``effort`` holding motor currents [A]; read with ``effort="current"`` and mapped
    onto the model's joints, the torques are the drive gains times the currents."""
    model = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint")
    published = sorted(model)  # elbow_joint, shoulder_lift_joint, shoulder_pan_joint, wrist_1
    rng = np.random.default_rng(6)
    k = 60
    q = rng.normal(size=(k, 4)).cumsum(axis=0) * 1e-2
    amps = rng.normal(size=(k, 4))
    order = [model.index(j) for j in published]
    start = 1_700_000_000 * 10**9
    msgs = [
        dict(name=published, position=q[i, order], effort=amps[i, order],
             stamp=start + 2_000_000 * i, bag=start + 2_000_000 * i + 5)
        for i in range(k)
    ]  # fmt: skip
    path = write_bag(tmp_path / "ur_bag", msgs, storage)
    log = read_log(path, ReaderOptions(effort="current"))
    assert log.meta["format"] == "rosbag2" and log.joint_names == tuple(published)
    assert log.tau is None and log.dq is None
    gains = dict(zip(model, (10.0, 11.0, 9.0, 4.0), strict=True))
    (segment,) = prepare_logs(log, model, drive_gains=gains).segments
    assert segment.joint_names == model
    np.testing.assert_array_equal(segment.q, q)
    np.testing.assert_allclose(segment.tau, amps * np.array([10.0, 11.0, 9.0, 4.0]), rtol=1e-15)
    np.testing.assert_allclose(segment.t, 2e-3 * np.arange(k), rtol=0, atol=1e-12)


@pytest.mark.parametrize("suffix", [".bag", ".mcap"])
def test_a_csv_log_converts_to_a_bag_and_back(tmp_path, suffix):
    """write_log(read_log("log.csv"), "log.bag"): the CSV reader gathers columns (column-major
    arrays), the bag writer serialises one row per message; the Log stores rows contiguously."""
    rng = np.random.default_rng(5)
    k = 30
    log = Log(
        t=np.arange(k) * 1e-3,
        joint_names=NAMES,
        q=rng.normal(size=(k, 3)),
        tau=rng.normal(size=(k, 3)),
        dq=rng.normal(size=(k, 3)),
    )
    csv = read_log(write_log(log, tmp_path / "log.csv"))
    assert all(getattr(csv, f).flags.c_contiguous for f in ("t", "q", "tau", "dq"))
    back = read_log(write_log(csv, tmp_path / f"log{suffix}"))
    assert back.meta["format"] == ("rosbag1" if suffix == ".bag" else "rosbag2")
    assert back.joint_names == NAMES
    for name in ("q", "tau", "dq"):
        np.testing.assert_array_equal(getattr(back, name), getattr(log, name))
    np.testing.assert_allclose(back.t, log.t, rtol=0, atol=1e-12)


def test_a_log_of_column_major_arrays_stores_rows_contiguously():
    q = np.asfortranarray(np.arange(12.0).reshape(4, 3))
    log = Log(t=np.arange(4) * 1e-3, joint_names=NAMES, q=q, tau=q[:, ::-1])
    assert log.q.flags.c_contiguous and log.tau.flags.c_contiguous
    np.testing.assert_array_equal(log.q, q)
    np.testing.assert_array_equal(log.tau, q[:, ::-1])


@pytest.mark.parametrize("ros2", [True, False])
def test_fast_decoder_equals_rosbags_deserialization(ros2):
    """dynid decodes JointState bytes itself (speed); it must agree with rosbags exactly."""
    store = get_typestore(Stores.ROS2_HUMBLE if ros2 else Stores.ROS1_NOETIC)
    js = store.types[JOINT_STATE]
    header = store.types["std_msgs/msg/Header"]
    time = store.types["builtin_interfaces/msg/Time"]
    rng = np.random.default_rng(4)
    decode = _Decoder(ros2)
    cache = {}
    for k in range(300):
        n = int(rng.integers(0, 5))
        names = ["j" * int(rng.integers(1, 9)) + str(i) for i in range(n)]
        arrays = [rng.normal(size=n) if rng.random() < 0.7 else np.zeros(0) for _ in range(3)]
        stamp = time(sec=int(rng.integers(0, 2**31)), nanosec=int(rng.integers(0, 10**9)))
        frame = "f" * int(rng.integers(0, 7))
        hdr = (
            header(stamp=stamp, frame_id=frame)
            if ros2
            else header(seq=k, stamp=stamp, frame_id=frame)
        )
        msg = js(header=hdr, name=names, position=arrays[0], velocity=arrays[1], effort=arrays[2])
        raw = (
            store.serialize_cdr(msg, JOINT_STATE)
            if ros2
            else store.serialize_ros1(msg, JOINT_STATE)
        )
        row = decode(raw, 7, cache)
        assert row[0] == stamp.sec * 10**9 + stamp.nanosec and row[1] == 7
        assert row[2] == tuple(names)
        for got, want in zip(row[3:], arrays, strict=True):
            np.testing.assert_array_equal(np.asarray(got, dtype=float), want)


def test_fast_decoder_is_used_only_for_the_standard_message_layout():
    from types import SimpleNamespace

    from dynid.logs.formats.rosbag import _fast_decoder

    store = get_typestore(Stores.ROS2_HUMBLE)
    assert _fast_decoder(SimpleNamespace(is2=True, typestore=store)) is not None
    custom = SimpleNamespace(fielddefs=dict(store.fielddefs))
    consts, fields = custom.fielddefs[JOINT_STATE]
    custom.fielddefs[JOINT_STATE] = (consts, fields[:-1])  # no effort field
    assert _fast_decoder(SimpleNamespace(is2=True, typestore=custom)) is None
    assert (
        _fast_decoder(SimpleNamespace(is2=False, typestore=store)) is None
    )  # ROS 1 Header has seq
