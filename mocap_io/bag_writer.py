"""Writing ROS bags with ``rosbags``: a take as a mocap driver would have recorded it (for tests, the fuzzer
and users who want their export as a bag), and any list of messages (the trajectory a robot plays,
:mod:`pipeline.outputs.ros2_export`).

``storage``: ``"mcap"`` or ``"sqlite3"`` writes a single ROS 2 file (``.mcap``, ``.db3``), ``"mcap-folder"``
or ``"sqlite3-folder"`` a ROS 2 bag folder (with ``metadata.yaml``), ``"ros1"`` a ROS 1 ``.bag``. Every bag
is written atomically: a reader never sees half of one."""
from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mocap_io.atomic import umask_mode
from mocap_io.ros_types import ODOMETRY, POSE_STAMPED, RIGID_BODIES, TF_MESSAGE, TRANSFORM_STAMPED, typestore
from mocap_io.take import Take

__all__ = ["STORAGES", "STYLES", "BagMessage", "write_messages", "write_take_bag", "ros_time", "ros_duration",
           "sec_nanosec", "header_msg", "pose_msg"]

STORAGES = ("mcap", "sqlite3", "mcap-folder", "sqlite3-folder", "ros1")
#: how a take's bodies are published: PoseStamped per body (VRPN), TransformStamped per body, Odometry per
#: body, one TFMessage per frame on /tf (under a static frame on /tf_static), MOCAP4ROS2's RigidBodies
STYLES = ("pose", "transform", "odometry", "tf", "rigidbodies")


@dataclass(frozen=True)
class BagMessage:
    """One message to write: its topic, type, receive time (ns) and the message object."""

    topic: str
    msgtype: str
    time_ns: int
    msg: object


def sec_nanosec(t_s: float) -> tuple[int, int]:
    """``t_s`` seconds (non-negative) as whole seconds and nanoseconds, as ROS stamps and durations hold them."""
    ns = int(round(float(t_s) * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


def ros_time(store, t_s: float):
    """A ``builtin_interfaces/Time`` of ``t_s`` seconds."""
    sec, nanosec = sec_nanosec(t_s)
    return store.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


def ros_duration(store, t_s: float):
    """A ``builtin_interfaces/Duration`` of ``t_s`` seconds."""
    sec, nanosec = sec_nanosec(t_s)
    return store.types["builtin_interfaces/msg/Duration"](sec=sec, nanosec=nanosec)


def header_msg(store, t_s: float, frame: str, ros1: bool = False, seq: int = 0):
    """A ``std_msgs/Header`` stamped ``t_s`` in ``frame`` (ROS 1's carries ``seq`` too)."""
    H = store.types["std_msgs/msg/Header"]
    return H(seq=seq, stamp=ros_time(store, t_s), frame_id=frame) if ros1 else H(stamp=ros_time(store, t_s), frame_id=frame)


def pose_msg(store, p, q):
    """A ``geometry_msgs/Pose`` of position ``p`` (3,) and xyzw quaternion ``q`` (4,)."""
    T = store.types
    return T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=float(p[0]), y=float(p[1]), z=float(p[2])),
                                       orientation=T["geometry_msgs/msg/Quaternion"](x=float(q[0]), y=float(q[1]),
                                                                                     z=float(q[2]), w=float(q[3])))


def _transform(store, header, child: str, p, q):
    T = store.types
    tr = T["geometry_msgs/msg/Transform"](translation=T["geometry_msgs/msg/Vector3"](x=float(p[0]), y=float(p[1]), z=float(p[2])),
                                          rotation=T["geometry_msgs/msg/Quaternion"](x=float(q[0]), y=float(q[1]),
                                                                                     z=float(q[2]), w=float(q[3])))
    return T[TRANSFORM_STAMPED](header=header, child_frame_id=child, transform=tr)


def _odometry(store, header, child: str, p, q):
    T = store.types
    pose = T["geometry_msgs/msg/PoseWithCovariance"](pose=pose_msg(store, p, q), covariance=np.zeros(36))
    zero = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    twist = T["geometry_msgs/msg/TwistWithCovariance"](twist=T["geometry_msgs/msg/Twist"](linear=zero, angular=zero),
                                                       covariance=np.zeros(36))
    return T[ODOMETRY](header=header, child_frame_id=child, pose=pose, twist=twist)


def _frames(take: Take):
    """Per frame index: (time, [(body, p, q)] of the bodies tracked in it), over the union of the times."""
    times = sorted({float(t) for b in take.bodies.values() for t in b.times_s})
    at = {t: [] for t in times}
    for name, b in take.bodies.items():
        for t, ok, p, q in zip(b.times_s, b.valid, b.positions_m, b.quaternions_xyzw):
            if ok:
                at[float(t)].append((name, p, q))
    return [(t, at[t]) for t in times]


def _take_messages(store, ros1: bool, take: Take, style: str, frame: str, t0_s: float, tf_parent: str | None):
    out = []
    for k, (t, seen) in enumerate(_frames(take)):
        ns = int(round((t0_s + t) * 1e9))
        hdr = header_msg(store, t0_s + t, frame, ros1, k)
        if style == "tf":
            parent = tf_parent or frame
            trs = [_transform(store, header_msg(store, t0_s + t, parent, ros1, k), n, p, q) for n, p, q in seen]
            out.append(BagMessage("/tf", TF_MESSAGE, ns, store.types[TF_MESSAGE](transforms=trs)))
        elif style == "rigidbodies":
            T = store.types
            rbs = [T["mocap4r2_msgs/msg/RigidBody"](rigid_body_name=n, markers=[], pose=pose_msg(store, p, q)) for n, p, q in seen]
            out.append(BagMessage("/rigid_bodies", RIGID_BODIES, ns, T[RIGID_BODIES](header=hdr, frame_number=k,
                                                                                      rigidbodies=rbs)))
        else:
            for n, p, q in seen:
                if style == "pose":
                    msg = store.types[POSE_STAMPED](header=hdr, pose=pose_msg(store, p, q))
                    out.append(BagMessage(f"/vrpn/{n}/pose", POSE_STAMPED, ns, msg))
                elif style == "transform":
                    out.append(BagMessage(f"/mocap/{n}/transform", TRANSFORM_STAMPED, ns, _transform(store, hdr, n, p, q)))
                else:
                    out.append(BagMessage(f"/mocap/{n}/odom", ODOMETRY, ns, _odometry(store, hdr, n, p, q)))
    return out


def write_take_bag(take: Take, path, style: str = "pose", storage: str = "mcap", frame: str = "world",
                   t0_s: float = 1.7e9, tf_static: dict | None = None) -> Path:
    """``take`` as a bag at ``path``: its bodies published in ``style`` (see :data:`STYLES`) in ``frame``,
    the header stamps ``t0_s`` + the take's times. ``tf_static`` ({child: (parent, x y z qx qy qz qw)}, style
    "tf") adds static frames; the bodies then hang under the last child given."""
    if style not in STYLES or storage not in STORAGES:
        raise ValueError(f"style must be one of {STYLES} and storage one of {STORAGES}")
    ros1 = storage == "ros1"
    store = typestore(ros1)
    parent = list(tf_static)[-1] if tf_static else None
    msgs = _take_messages(store, ros1, take, style, frame, t0_s, parent)
    if tf_static:
        trs = [_transform(store, header_msg(store, t0_s, par, ros1, 0), child, pq[:3], pq[3:])
               for child, (par, pq) in tf_static.items()]
        first = msgs[0].time_ns if msgs else int(t0_s * 1e9)
        msgs.insert(0, BagMessage("/tf_static", TF_MESSAGE, first, store.types[TF_MESSAGE](transforms=trs)))
    return write_messages(msgs, path, storage)


def _write(store, ros1: bool, messages: list[BagMessage], target: Path, plugin) -> None:
    if ros1:
        from rosbags.rosbag1 import Writer  # noqa: PLC0415 (rosbags loads only for a bag)
        writer = Writer(target)
    else:
        from rosbags.rosbag2 import Writer  # noqa: PLC0415
        writer = Writer(target, version=9, storage_plugin=plugin)
    serialize = store.serialize_ros1 if ros1 else store.serialize_cdr
    with writer:
        conns = {}
        for m in messages:
            if m.topic not in conns:
                conns[m.topic] = writer.add_connection(m.topic, m.msgtype, typestore=store)
            writer.write(conns[m.topic], m.time_ns, serialize(m.msg, m.msgtype))


def write_messages(messages: Iterable[BagMessage], path, storage: str = "mcap") -> Path:
    """The messages (in time order) as a bag at ``path`` (see the module for ``storage``), atomically."""
    from rosbags.rosbag2 import StoragePlugin  # noqa: PLC0415

    if storage not in STORAGES:
        raise ValueError(f"storage must be one of {STORAGES}, not {storage!r}")
    path = Path(path)
    ros1 = storage == "ros1"
    store = typestore(ros1)
    messages = sorted(messages, key=lambda m: m.time_ns)
    plugin = StoragePlugin.MCAP if storage.startswith("mcap") else StoragePlugin.SQLITE3
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    try:
        target = tmp / ("bag.bag" if ros1 else "bag")
        _write(store, ros1, messages, target, plugin)
        if ros1 or storage.endswith("-folder"):
            done = target
        else:  # the single storage file of the folder the writer made
            done = next(target.glob("*.mcap" if plugin == StoragePlugin.MCAP else "*.db3"))
        for f in [done, *done.rglob("*")] if done.is_dir() else [done]:
            os.chmod(f, umask_mode() | (0o111 if f.is_dir() else 0))
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        os.replace(done, path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return path
