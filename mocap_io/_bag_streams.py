"""The pose samples of a bag's streams, one :class:`Stream` per body and topic, and the transforms of
``/tf`` and ``/tf_static`` (:class:`TfSamples`), read with ``rosbags``' ``AnyReader``.

A bag ``rosbags`` cannot open or decode (truncated, not a bag, a message that does not fit its type) is
one :class:`MocapFormatError` naming the file, and the topic and message where it is known."""
from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mocap_io._table import MAX_ABS_VALUE, first_out_of_range
from mocap_io.errors import MocapFormatError
from mocap_io.ros_types import MOCAP_TYPES, ODOMETRY, POSE_STAMPED, RIGID_BODIES, TF_MESSAGE, TRANSFORM_STAMPED, typestore

__all__ = ["Stream", "TfSamples", "read_streams", "bag_kind", "body_name_of_topic"]

_MAGIC = {b"#ROSBAG V2.0": "ROS 1 bag", b"SQLite format 3\x00": "ROS 2 bag (sqlite3)", b"\x89MCAP": "ROS 2 bag (mcap)"}
#: a topic's last part that names what it carries, not the body
_GENERIC = {"pose", "pose_stamped", "posestamped", "odom", "odometry", "transform", "tf", "rigid_body", "data"}


def bag_kind(path) -> str | None:
    """What kind of bag ``path`` is ("ROS 1 bag", "ROS 2 bag (mcap)", ...), or None for no bag."""
    p = Path(path)
    if p.is_dir():
        return "ROS 2 bag folder" if (p / "metadata.yaml").is_file() else None
    try:
        with open(p, "rb") as fh:
            head = fh.read(16)
    except OSError:
        return None
    return next((kind for magic, kind in _MAGIC.items() if head.startswith(magic)), None)


def body_name_of_topic(topic: str) -> str:
    """The tracker's name in a topic: ``/vrpn/nut/pose`` -> ``nut``, ``/mocap/hub`` -> ``hub``."""
    parts = [p for p in re.split(r"/+", topic) if p]
    while len(parts) > 1 and parts[-1].lower() in _GENERIC:
        parts.pop()
    return parts[-1] if parts else topic


@dataclass
class _Samples:
    """Pose samples as they are read: header stamps and receive times (ns), message indices, frames."""

    stamps: list = field(default_factory=list)
    bag: list = field(default_factory=list)
    index: list = field(default_factory=list)
    frames: list = field(default_factory=list)
    pq: list = field(default_factory=list)  # x y z qx qy qz qw

    def add(self, stamp: int, bag: int, index: int, frame: int, pq) -> None:
        self.stamps.append(stamp)
        self.bag.append(bag)
        self.index.append(index)
        self.frames.append(frame)
        self.pq.append(pq)


@dataclass(frozen=True)
class Stream:
    """One body's samples from one topic: poses in ``frame`` (the header's frame_id)."""

    topic: str
    msgtype: str
    body: str
    frame: str
    stamps_ns: np.ndarray
    bag_ns: np.ndarray
    index: np.ndarray
    frames: np.ndarray
    P: np.ndarray
    Q: np.ndarray


def _stream(topic: str, msgtype: str, body: str, frame: str, s: _Samples) -> Stream:
    pq = np.asarray(s.pq, dtype=float).reshape(-1, 7)
    return Stream(topic, msgtype, body, frame, np.asarray(s.stamps, dtype=np.int64), np.asarray(s.bag, dtype=np.int64),
                  np.asarray(s.index, dtype=np.int64), np.asarray(s.frames, dtype=np.int64), pq[:, :3], pq[:, 3:])


@dataclass
class TfSamples:
    """The transforms of ``/tf`` (dynamic) and ``/tf_static``, by (parent, child) edge."""

    dynamic: dict = field(default_factory=dict)  # (parent, child) -> _Samples
    static: dict = field(default_factory=dict)  # (parent, child) -> (x y z qx qy qz qw)


def _stamp(header) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def _pose(p, q) -> tuple:
    return (p.x, p.y, p.z, q.x, q.y, q.z, q.w)


def _add(out: dict, key, topic, msgtype, body, frame, stamp, bag, k, n, pq) -> None:
    if key not in out:
        out[key] = (topic, msgtype, body, frame, _Samples())
    out[key][4].add(stamp, bag, k, n, pq)


def _message(msg, msgtype: str, topic: str, k: int, bag: int, streams: dict, tf: TfSamples) -> None:
    """Sort one deserialized message's poses into ``streams`` and ``tf``."""
    if msgtype == POSE_STAMPED:
        _add(streams, topic, topic, msgtype, body_name_of_topic(topic), msg.header.frame_id, _stamp(msg.header), bag, k, k,
             _pose(msg.pose.position, msg.pose.orientation))
    elif msgtype in (TRANSFORM_STAMPED, ODOMETRY):
        pose = ((msg.transform.translation, msg.transform.rotation) if msgtype == TRANSFORM_STAMPED
                else (msg.pose.pose.position, msg.pose.pose.orientation))
        body = msg.child_frame_id.strip("/") or body_name_of_topic(topic)
        _add(streams, (topic, body), topic, msgtype, body, msg.header.frame_id, _stamp(msg.header), bag, k, k,
             _pose(*pose))
    elif msgtype == RIGID_BODIES:
        for rb in msg.rigidbodies:
            _add(streams, (topic, rb.rigid_body_name), topic, msgtype, rb.rigid_body_name, msg.header.frame_id,
                 _stamp(msg.header), bag, k, int(msg.frame_number), _pose(rb.pose.position, rb.pose.orientation))
    elif msgtype == TF_MESSAGE:
        for t in msg.transforms:
            edge = (t.header.frame_id.strip("/"), t.child_frame_id.strip("/"))
            pq = _pose(t.transform.translation, t.transform.rotation)
            if topic == "/tf_static":
                tf.static[edge] = pq
            else:
                tf.dynamic.setdefault(edge, _Samples()).add(_stamp(t.header), bag, k, k, pq)


def _open(path: Path):
    from rosbags.highlevel import AnyReader  # noqa: PLC0415 (rosbags loads only for a bag)

    ros1 = bag_kind(path) == "ROS 1 bag"
    if ros1 != (path.suffix == ".bag"):  # rosbags tells the versions apart by the name
        raise MocapFormatError(path, "a ROS 1 bag must end in .bag, and only a ROS 1 bag may")
    return AnyReader([path], default_typestore=typestore(ros1))


def read_streams(path: Path, topics: Sequence[str] | None = None) -> tuple[list[Stream], TfSamples | None, list]:
    """The pose streams of the bag (a ``/tf`` in ``topics`` includes ``/tf_static``), its TF samples (None
    without ``/tf``) and every (topic, message type, message count) in it."""
    want = None if topics is None else set(topics) | ({"/tf_static"} if "/tf" in topics else set())
    streams: dict = {}
    tf = TfSamples()
    info, seen_tf = [], False
    topic, k = "", -1
    try:
        with _open(path) as reader:
            info = sorted((name, ti.msgtype or "?", int(ti.msgcount)) for name, ti in reader.topics.items())
            conns = [c for c in reader.connections if c.msgtype in MOCAP_TYPES and (want is None or c.topic in want)]
            if want is not None and not conns:
                raise MocapFormatError(path, f"no rigid-body stream on {', '.join(sorted(topics))}; topics: "
                                             f"{', '.join(f'{t} ({m})' for t, m, _ in info) or 'none'}")
            counts: dict = {}
            for conn, bag_ns, raw in reader.messages(connections=conns):
                topic = conn.topic
                k = counts[topic] = counts.get(topic, -1) + 1
                msg = reader.deserialize(raw, conn.msgtype)
                seen_tf |= conn.msgtype == TF_MESSAGE
                _message(msg, conn.msgtype, topic, k, int(bag_ns), streams, tf)
    except MocapFormatError:
        raise
    except Exception as e:  # noqa: BLE001 - rosbags, sqlite3, struct, mcap: a bag it cannot read, one line
        where = f"topic {topic}, message {k}: " if topic else ""
        text = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise MocapFormatError(path, f"{where}cannot read the bag ({type(e).__name__}: {text[:200]})") from None
    out = [_stream(*v) for v in streams.values()]
    for s in out:
        _in_range(path, s.topic, s.index, np.hstack([s.P, s.Q]))
    for (parent, child), smp in tf.dynamic.items():
        _in_range(path, "/tf", np.asarray(smp.index), np.asarray(smp.pq, dtype=float).reshape(-1, 7))
    for edge, pq in tf.static.items():
        _in_range(path, "/tf_static", np.zeros(1, dtype=np.int64), np.asarray(pq, dtype=float).reshape(1, 7))
    return out, (tf if seen_tf else None), info


def _in_range(path, topic: str, index: np.ndarray, pq: np.ndarray) -> None:
    """A pose value beyond :data:`~mocap_io._table.MAX_ABS_VALUE` (infinities included; NaN is an occlusion)
    is an error naming the message."""
    at = first_out_of_range(pq, MAX_ABS_VALUE)
    if at is not None:
        raise MocapFormatError(path, f"topic {topic}, message {int(index[at[0]])}: a pose value {pq[at]:g} is out of range")
