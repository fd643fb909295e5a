"""ROS bags (:mod:`mocap_io.bags`): the bags are made here, with ``rosbags``, from the committed Motive take of
remove_nut; every storage and every driver's message style reads back as the take it was made from."""
import dataclasses
import subprocess
import sys

import numpy as np
import pytest

import mocap_io
from mocap_io import MocapFormatError
from mocap_io.bag_writer import STYLES, BagMessage, write_messages, write_take_bag
from mocap_io.ros_types import POSE_STAMPED, typestore
from mocap_io.transforms import quat_to_matrix, rpy_to_matrix, matrix_to_quat
from tasks import demo_path

EXT = {"mcap": ".mcap", "sqlite3": ".db3", "ros1": ".bag", "mcap-folder": "", "sqlite3-folder": ""}


@pytest.fixture(scope="module")
def take():
    t = mocap_io.read(demo_path("remove_nut"))
    names = {"lug_nut": "nut", "hub": "hub"}
    return dataclasses.replace(t, bodies={names[n]: dataclasses.replace(b, name=names[n]) for n, b in t.bodies.items()})


def _same_poses(want, got, t0=1.7e9, R=np.eye(3), p=np.zeros(3)):
    """``got`` is ``want`` on the bag's frame grid, its times ``t0`` on, in a frame where ``want``'s stands at
    (R, p)."""
    assert set(got.body_names) == set(want.body_names)
    for n in want.body_names:
        a, b = want.body(n), got.body(n)
        first = np.flatnonzero(a.valid)[0]
        a_idx = np.arange(first, first + len(b.times_s))
        assert np.array_equal(a.valid[a_idx], b.valid), n  # lost frames come back as occluded ones
        assert np.abs(a.times_s[a_idx] - (b.times_s - t0)).max() < 1e-6
        v = b.valid
        assert np.abs(a.positions_m[a_idx][v] @ R.T + p - b.positions_m[v]).max() < 1e-6
        Ra, Rb = quat_to_matrix(a.quaternions_xyzw[a_idx][v]), quat_to_matrix(b.quaternions_xyzw[v])
        assert np.abs(R @ Ra - Rb).max() < 1e-9


@pytest.mark.parametrize("storage", list(EXT))
def test_every_storage_reads_back_as_the_take(take, storage, tmp_path):
    f = write_take_bag(take, tmp_path / f"take{EXT[storage]}", storage=storage)
    got = mocap_io.read(f)
    assert got.metadata.format == "rosbag" and "header stamps" in got.metadata.time_source
    _same_poses(take, got)
    assert any("nut" in n and "occluded" in n for n in got.metadata.notes)


@pytest.mark.parametrize("style", STYLES)
def test_every_driver_style_reads_back_as_the_take(take, style, tmp_path):
    got = mocap_io.read(write_take_bag(take, tmp_path / "take.mcap", style=style))
    _same_poses(take, got)


def test_tf_chains_resolve_to_the_fixed_frame(take, tmp_path):
    """The bodies hang under a static 'mocap' frame, turned and moved in 'world'; by default they are read in
    the root frame (world), and with ``frame`` in 'mocap' itself."""
    R = rpy_to_matrix(np.radians([0.0, 0.0, 90.0]))
    p = np.array([1.0, -2.0, 0.5])
    static = {"mocap": ("world", (*p, *matrix_to_quat(R)))}
    f = write_take_bag(take, tmp_path / "tf.bag", style="tf", storage="ros1", tf_static=static)
    _same_poses(take, mocap_io.read(f), R=R, p=p)
    _same_poses(take, mocap_io.read(f, frame="mocap"))
    with pytest.raises(MocapFormatError, match="frame 'lab' is not in /tf"):
        mocap_io.read(f, frame="lab")


def test_topics_pick_a_stream_and_a_body_on_two_streams_is_kept_once(take, tmp_path):
    store = typestore(False)
    a = write_take_bag(take, tmp_path / "a.mcap", style="pose")
    b = write_take_bag(take, tmp_path / "b.mcap", style="tf")
    msgs = []
    for f in (a, b):  # the same bodies on /vrpn/*/pose and on /tf, as natnet_ros2 publishes them
        from rosbags.highlevel import AnyReader
        with AnyReader([f]) as r:
            for c, t, raw in r.messages():
                msgs.append(BagMessage(c.topic, c.msgtype, t, r.deserialize(raw, c.msgtype)))
    both = write_messages(msgs, tmp_path / "both.mcap")
    got = mocap_io.read(both)
    assert got.body_names == ["hub", "nut"] or set(got.body_names) == {"hub", "nut"}
    assert any("also on /tf" in n for n in got.metadata.notes)  # PoseStamped kept, the TF copy named
    only = mocap_io.read(both, topics=["/vrpn/nut/pose"])
    assert only.body_names == ["nut"]
    assert store is typestore(False)


def test_zero_stamps_take_the_receive_time(take, tmp_path):
    store = typestore(False)
    H, T = store.types["std_msgs/msg/Header"], store.types["builtin_interfaces/msg/Time"]
    P, Pose = store.types[POSE_STAMPED], store.types["geometry_msgs/msg/Pose"]
    pt, q = store.types["geometry_msgs/msg/Point"], store.types["geometry_msgs/msg/Quaternion"]
    msgs = [BagMessage("/vrpn/tool/pose", POSE_STAMPED, 10**9 + k * 10**7,
                       P(header=H(stamp=T(sec=0, nanosec=0), frame_id="world"),
                         pose=Pose(position=pt(x=0.01 * k, y=0.0, z=0.0), orientation=q(x=0.0, y=0.0, z=0.0, w=1.0))))
            for k in range(20)]
    got = mocap_io.read(write_messages(msgs, tmp_path / "z.db3", storage="sqlite3"))
    tr = got.body("tool")
    assert "receive time" in got.metadata.time_source and np.allclose(np.diff(tr.times_s), 0.01)


def _pose_msgs(qs, store=None):
    store = store or typestore(False)
    H, T = store.types["std_msgs/msg/Header"], store.types["builtin_interfaces/msg/Time"]
    P, Pose = store.types[POSE_STAMPED], store.types["geometry_msgs/msg/Pose"]
    pt, q = store.types["geometry_msgs/msg/Point"], store.types["geometry_msgs/msg/Quaternion"]
    return [BagMessage("/vrpn/tool/pose", POSE_STAMPED, 10**9 + k * 10**7,
                       P(header=H(stamp=T(sec=1, nanosec=k * 10**7), frame_id="world"),
                         pose=Pose(position=pt(x=0.0, y=0.0, z=0.0), orientation=q(x=a, y=b, z=c, w=d))))
            for k, (a, b, c, d) in enumerate(qs)]


def test_a_nan_quaternion_is_an_occluded_frame_and_a_wrong_one_an_error(tmp_path):
    good = [(0.0, 0.0, 0.0, 1.0)] * 10
    nan = good[:4] + [(np.nan, np.nan, np.nan, np.nan)] + good[5:]
    tr = mocap_io.read(write_messages(_pose_msgs(nan), tmp_path / "n.mcap")).body("tool")
    assert tr.valid.tolist() == [True] * 4 + [False] + [True] * 5
    two = good[:6] + [(0.0, 0.0, 0.0, 2.0)] + good[7:]
    with pytest.raises(MocapFormatError, match=r"topic /vrpn/tool/pose, message 6: .*quaternion norm 2\.000"):
        mocap_io.read(write_messages(_pose_msgs(two), tmp_path / "t.mcap"))


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "mocap_io", *map(str, args)], capture_output=True, text=True, timeout=120)


def test_info_lists_the_topics_their_rates_and_bodies(take, tmp_path):
    f = write_take_bag(take, tmp_path / "take.bag", storage="ros1")
    r = _cli("info", f)
    assert r.returncode == 0, r.stderr
    assert "topic /vrpn/nut/pose (geometry_msgs/msg/PoseStamped): 1011 messages at 120 Hz: bodies 'nut'" in r.stdout


@pytest.mark.parametrize("cut", [0.3, 0.7, 0.98])
def test_a_truncated_bag_is_one_error_line_and_nothing_written(take, cut, tmp_path):
    for storage in ("mcap", "ros1", "sqlite3"):
        f = write_take_bag(take, tmp_path / f"take{EXT[storage]}", storage=storage)
        data = f.read_bytes()
        f.write_bytes(data[:int(len(data) * cut)])
        out = tmp_path / "out.csv"
        r = _cli("convert", f, "--out", out)
        assert r.returncode in (0, 2) and "Traceback" not in r.stderr, r.stderr
        if r.returncode == 2:
            assert len(r.stderr.strip().splitlines()) == 1 and r.stderr.startswith(f"error: {f}")
            assert not out.exists()


def test_bad_arguments_name_what_is_wrong(take, tmp_path):
    f = write_take_bag(take, tmp_path / "take.mcap")
    r = _cli("convert", f, "--out", tmp_path / "o.csv", "--topic", "/nothing")
    assert r.returncode == 2 and "no rigid-body stream on /nothing" in r.stderr and "/vrpn/nut/pose" in r.stderr
    r = _cli("convert", f, "--out", tmp_path / "o.csv", "--body", "wheel")
    assert r.returncode == 2 and "no rigid body named 'wheel'" in r.stderr
    assert not (tmp_path / "o.csv").exists()
    empty = write_messages([], tmp_path / "empty.mcap")
    r = _cli("info", empty)
    assert r.returncode == 2 and "no rigid-body stream" in r.stderr


def test_tf_frames_in_a_loop_are_one_error_line(tmp_path):
    from mocap_io.bag_writer import header_msg, pose_msg
    from mocap_io.ros_types import TF_MESSAGE, TRANSFORM_STAMPED

    store = typestore(False)
    T = store.types

    def tr(parent, child, t):
        p = pose_msg(store, (0.1, 0, 0), (0, 0, 0, 1))
        v = T["geometry_msgs/msg/Vector3"](x=p.position.x, y=p.position.y, z=p.position.z)
        return T[TRANSFORM_STAMPED](header=header_msg(store, t, parent), child_frame_id=child,
                                    transform=T["geometry_msgs/msg/Transform"](translation=v, rotation=p.orientation))

    msgs = [BagMessage("/tf", TF_MESSAGE, 10**9 + k * 10**7,
                       T[TF_MESSAGE](transforms=[tr("a", "b", 1 + k * 0.01), tr("b", "a", 1 + k * 0.01)]))
            for k in range(5)]
    r = _cli("info", write_messages(msgs, tmp_path / "loop.mcap"))
    assert r.returncode == 2 and "form a loop" in r.stderr and "Traceback" not in r.stderr, r.stderr
