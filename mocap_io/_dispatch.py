"""Reading any export: the format detected from the content, then its reader."""
from __future__ import annotations

import os
from pathlib import Path

from mocap_io._table import Source
from mocap_io.bags import bag_kind, read_bag
from mocap_io.c3d import is_c3d, read_c3d
from mocap_io.errors import MocapFormatError
from mocap_io.motive import read_motive
from mocap_io.qualisys import read_qualisys
from mocap_io.ros import read_ros1, read_ros2
from mocap_io.take import Take
from mocap_io.tum import read_tum
from mocap_io.vicon import VICON_SECTIONS, read_vicon

__all__ = ["read", "detect_format", "FORMATS"]

_BINARY_SUFFIXES = {".bag": "a ROS 1 bag", ".db3": "a ROS 2 bag (sqlite3)", ".mcap": "a ROS 2 bag (mcap)",
                    ".c3d": "a C3D file"}
FORMATS = ("motive", "vicon", "qualisys", "ros1", "ros2", "tum", "rosbag", "c3d")
_DEFAULT_UP = {"motive": "y", "vicon": "z", "qualisys": "z", "ros1": "z", "ros2": "z", "tum": "z", "rosbag": "z",
               "c3d": "z"}


def detect_format(path) -> str:
    """The export format, from the file's first bytes and lines (not its name). A readable file named like a
    bag or a C3D file that is neither, nor a text export, is refused as not what its name claims."""
    if bag_kind(path) is not None:
        return "rosbag"
    if is_c3d(path):
        return "c3d"
    try:
        return _text_format(path)
    except MocapFormatError:
        claimed = _BINARY_SUFFIXES.get(Path(path).suffix.lower())
        if claimed is None or not (Path(path).is_file() and os.access(path, os.R_OK)):
            raise
        raise MocapFormatError(path, f"not {claimed} (its first bytes are no such header), nor a text "
                                     "mocap export") from None


def _text_format(path) -> str:
    """The text export format of ``path``, from its first lines."""
    src = Source.open(path)
    path = src.path
    lines = [line for _, line in src.head_lines(50) if line.strip()]
    if not lines:
        raise MocapFormatError(path, "empty file")
    first = lines[0]
    if first.startswith("Format Version"):
        return "motive"
    if first.split(",")[0].strip() in VICON_SECTIONS:
        return "vicon"
    key = first.split("\t")[0].strip()
    if key in ("NO_OF_FRAMES", "FILE_VERSION", "NO_OF_CAMERAS", "NO_OF_BODIES") or any(l.startswith("BODY_NAMES\t") for l in lines):
        return "qualisys"
    if first.startswith("%time"):
        return "ros1"
    cells = first.split(",")
    if len(cells) >= 10:
        try:
            int(cells[0]), int(cells[1])
            float(cells[4])
            return "ros2"
        except ValueError:
            pass
    data = [l for l in lines if not l.lstrip().startswith("#")]
    if data and all(len(l.replace(",", " ").split()) == 8 for l in data[:10]):
        try:
            [float(v) for v in data[0].replace(",", " ").split()]
            return "tum"
        except ValueError:
            pass
    raise MocapFormatError(path, "unknown mocap format (supported: OptiTrack Motive CSV, Vicon Nexus CSV, Qualisys "
                                 "6D TSV, ROS1 'rostopic echo -p' CSV, ROS2 'topic echo --csv', TUM; ROS 1 and "
                                 "ROS 2 bags; C3D)", row=1)


def read(path, format: str = "auto", up: str | None = None, units: str | None = None, markers: bool = True,
         **kwargs) -> Take:
    """Read a mocap export. ``format``: ``"auto"`` or one of :data:`FORMATS`. ``up``: the source world's up
    axis (default: the format's own: Motive Y-up, the others Z-up). ``units``: override or supply the length
    unit (``m``, ``cm``, ``mm``) where the format allows; formats with a fixed unit (ROS and TUM metres,
    Qualisys millimetres) refuse any other. ``markers=False`` skips the marker columns (Motive) and
    sections (Vicon ``Trajectories``). A ROS bag takes ``topics`` and ``frame`` (:func:`mocap_io.bags.read_bag`).
    Every malformed input raises :class:`MocapFormatError`."""
    path = Path(path)
    if format != "auto" and format not in FORMATS:
        raise ValueError(f"format must be 'auto' or one of {', '.join(FORMATS)}; not {format!r}")
    fmt = detect_format(path) if format == "auto" else format
    up = up or _DEFAULT_UP[fmt]
    if fmt == "rosbag":
        return read_bag(path, up=up, units=units, **kwargs)
    if fmt == "c3d":
        return read_c3d(path, up=up, units=units, **kwargs)
    if fmt == "motive":
        return read_motive(path, units=units, up=up, markers=markers, **kwargs)
    if fmt == "vicon":
        return read_vicon(path, units=units, up=up, markers=markers, **kwargs)
    if fmt == "qualisys":
        return read_qualisys(path, units=units, up=up, **kwargs)
    if fmt == "ros1":
        return read_ros1(path, up=up, units=units, **kwargs)
    if fmt == "ros2":
        return read_ros2(path, up=up, units=units, **kwargs)
    return read_tum(path, up=up, units=units, **kwargs)
