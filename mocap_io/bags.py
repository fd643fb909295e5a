"""ROS 1 and ROS 2 bags: ``.bag``, ``.db3``, ``.mcap`` or a ROS 2 bag folder, read with ``rosbags`` (pure
Python, no ROS installed).

The streams of the drivers labs record mocap with:

- ``geometry_msgs/PoseStamped`` (``vrpn_client_ros``, ``vrpn_mocap``, ``mocap_optitrack``, ``natnet_ros2``):
  one body per topic, named by the topic (``/vrpn/<tracker>/pose`` -> ``<tracker>``);
- ``geometry_msgs/TransformStamped`` and ``nav_msgs/Odometry`` (the Qualisys driver): named by
  ``child_frame_id`` (the topic where it is empty);
- ``tf2_msgs/TFMessage`` on ``/tf`` and ``/tf_static``: every frame that a dynamic transform moves is a
  body, its chain resolved to one fixed frame (``frame``, default: the root of the tree);
- ``mocap4r2_msgs/RigidBodies`` (MOCAP4ROS2): one body per ``rigid_body_name``.

Times come from the messages' header stamps; a stream whose stamps are all zero takes the bag's receive
time instead, and says so. ROS is metres and Z-up (REP 103). ``topics`` keeps only some streams; where two
streams give a body of one name, the first in the order above is kept, and the take says which.
"""
from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from mocap_io._bag_streams import Stream, bag_kind, body_name_of_topic, read_streams
from mocap_io._common import check_args, make_track, quaternion_rows
from mocap_io.errors import MocapFormatError
from mocap_io.ros_types import MOCAP_TYPES
from mocap_io.take import Take, TakeMetadata
from mocap_io.tf_tree import resolve_tf

__all__ = ["is_bag", "bag_kind", "read_bag", "body_name_of_topic"]

log = logging.getLogger(__name__)

def is_bag(path) -> bool:
    return bag_kind(path) is not None


def _pick(streams: list[Stream], notes: list[str]) -> dict[str, Stream]:
    """One stream per body name: the first by message type (the module's order), then by topic."""
    rank = {t: k for k, t in enumerate(MOCAP_TYPES)}
    out: dict[str, Stream] = {}
    for s in sorted(streams, key=lambda s: (rank.get(s.msgtype, 99), s.topic)):
        if s.body in out:
            notes.append(f"body {s.body!r} is also on {s.topic} ({s.msgtype}): kept {out[s.body].topic}; "
                         f"choose with topics")
            continue
        out[s.body] = s
    return dict(sorted(out.items(), key=lambda kv: streams.index(kv[1])))


def _track(path, s: Stream, up: str):
    """The body's track, its times from header stamps (the receive time where every stamp is 0), in time
    order; an exact repeat is dropped, a quaternion that is not a unit one is an error naming the message."""
    t_ns = s.stamps_ns if np.any(s.stamps_ns) else s.bag_ns
    order = np.argsort(t_ns, kind="stable")
    t = (t_ns[order] // 1_000_000_000).astype(float) + (t_ns[order] % 1_000_000_000) * 1e-9
    P, Q, idx = s.P[order], s.Q[order], s.index[order]
    same = np.flatnonzero(np.diff(t_ns[order]) == 0) + 1
    keep = np.ones(len(t), dtype=bool)
    keep[same] = False
    qn, _, bad = quaternion_rows(Q, P)
    if len(bad):
        raise MocapFormatError(path, f"topic {s.topic}, message {int(idx[bad[0]])}: body {s.body!r}: quaternion norm "
                                     f"{float(qn[bad[0]]):.3f} is not 1")
    t, P, Q, frames, missing = _on_grid(t[keep], P[keep], Q[keep], s.frames[order][keep])
    tr = make_track(s.body, frames, t, P, Q, 1.0, up)
    how = "header stamps" if np.any(s.stamps_ns) else "the bag's receive time (every header stamp is 0)"
    return tr, int(len(keep) - keep.sum()), how, missing


def _on_grid(t, P, Q, frames):
    """The samples on the tracker's frame grid: a driver publishes nothing for a frame the tracker lost, so
    where consecutive stamps of a regular stream (nine in ten steps within a quarter of the median step)
    lie k steps apart, the k - 1 frames between are put back as occluded ones, as an export shows them."""
    if len(t) < 3:
        return t, P, Q, frames, 0
    d = np.diff(t)
    dt = float(np.median(d))
    if not dt > 0 or np.mean(np.abs(d - dt) <= 0.25 * dt) < 0.9:
        return t, P, Q, frames, 0
    k = np.maximum(np.rint(d / dt).astype(np.int64), 1)
    if np.all(k == 1):
        return t, P, Q, frames, 0
    at = np.concatenate([[0], np.cumsum(k)])  # each sample's frame on the grid
    n = int(at[-1]) + 1
    if n > 4 * len(t) + 10_000:  # stamps hours apart are no lost frames: leave the stream as it is
        return t, P, Q, frames, 0
    tg = np.interp(np.arange(n), at, t)  # the lost frames evenly between their neighbours
    Pg, Qg = np.full((n, 3), np.nan), np.full((n, 4), np.nan)
    Pg[at], Qg[at] = P, Q
    fg = np.arange(n) + (int(frames[0]) if len(frames) else 0)
    return tg, Pg, Qg, fg, int(n - len(t))


def _topic_lines(info, streams: list[Stream], bodies: dict, topics) -> list[str]:
    """One line per topic of the bag: its type, messages, rate and the bodies read from it."""
    out = []
    for topic, msgtype, count in info:
        used = list(dict.fromkeys(s.body for s in streams if s.topic == topic and s.body in bodies))
        t = bodies[used[0]].times_s if used else np.empty(0)
        rate = f" at {1.0 / np.median(np.diff(t)):.4g} Hz" if len(t) > 1 and np.ptp(t) > 0 else ""
        what = (f"bodies {', '.join(map(repr, used))}" if used else "the static frames of the TF chains"
                if topic == "/tf_static" else "not read" if msgtype not in MOCAP_TYPES
                else "left out (not among the topics asked for)" if topics and topic not in topics else "no body kept")
        out.append(f"topic {topic} ({msgtype}): {count} messages{rate}: {what}")
    return out


def read_bag(path, topics: Sequence[str] | None = None, frame: str | None = None, up: str = "z",
             units: str | None = None) -> Take:
    """Read the rigid bodies of a bag (see the module). ``topics``: only these topics (``/tf`` and
    ``/tf_static`` count as one source: give ``/tf``); ``frame``: the fixed frame TF chains resolve to."""
    check_args(None, up)
    path = Path(path)
    if units not in (None, "m"):
        raise MocapFormatError(path, f"--units {units} does not apply: ROS messages are in metres")
    kind = bag_kind(path)
    if kind is None:
        raise MocapFormatError(path, "not a ROS bag (.bag, .db3, .mcap or a folder with metadata.yaml)")
    notes: list[str] = []
    streams, tf, info = read_streams(path, topics)
    if tf is not None:
        streams += resolve_tf(path, tf, frame, notes)
    elif frame is not None:
        raise MocapFormatError(path, f"frame {frame!r}: the bag has no /tf to resolve frames with")
    if not streams:
        wanted = f" on {', '.join(topics)}" if topics else ""
        raise MocapFormatError(path, f"no rigid-body stream{wanted} (message types read: {', '.join(MOCAP_TYPES)}; "
                                     f"topics: {', '.join(f'{t} ({m})' for t, m, _ in info) or 'none'})")
    bodies, warnings, sources = {}, [], set()
    for name, s in _pick(streams, notes).items():
        tr, repeats, how, missing = _track(path, s, up)
        bodies[name] = tr
        sources.add(how)
        if repeats:
            warnings.append(f"body {name!r}: dropped {repeats} messages that repeat the previous stamp")
        if missing:
            notes.append(f"body {name!r}: {missing} frames without a message on its "
                         f"{1.0 / np.median(np.diff(tr.times_s)):.4g} Hz grid are occluded frames")
    notes[:0] = _topic_lines(info, streams, bodies, topics)
    for w in warnings:
        log.warning("%s: %s", path, w)
    rates = [1.0 / np.median(np.diff(b.times_s)) for b in bodies.values() if len(b.times_s) > 1 and np.ptp(b.times_s) > 0]
    rate = float(np.median(rates)) if rates else float("nan")
    md = TakeMetadata(format="rosbag", version=kind, capture_rate_hz=rate, export_rate_hz=rate, units="m",
                      units_source="ROS messages are in metres", rotation_type="Quaternion", up_axis=up,
                      source_path=str(path), notes=tuple(notes), warnings=tuple(warnings),
                      time_source=" and ".join(sorted(sources)))
    return Take(bodies=bodies, metadata=md)
