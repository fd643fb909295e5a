"""Import motion-capture exports into rigid-body pose tracks (metres, Z-up, xyzw quaternions).

:func:`read` detects the format from the content; each format also has its own reader. All readers
return a :class:`Take` whose tracks are in our world convention and whose occluded frames are NaN (never
invented), and raise :class:`MocapFormatError` (one line: file, row, problem) for malformed input.

The names below are imported on first use: a process that needs only :mod:`mocap_io.transforms` (the
planner's and the exploration's workers) does not pay for pandas and polars (0.6 s).
"""
from importlib import import_module

_EXPORTS = {
    "read": "_dispatch", "detect_format": "_dispatch", "FORMATS": "_dispatch",
    "read_motive": "motive", "write_motive": "motive_writer", "read_vicon": "vicon", "read_qualisys": "qualisys",
    "read_ros1": "ros", "read_ros2": "ros", "read_tum": "tum", "write_canonical": "canonical",
    "read_bag": "bags", "is_bag": "bags", "write_take_bag": "bag_writer", "read_c3d": "c3d", "write_c3d": "c3d",
    "Take": "take", "TakeMetadata": "take", "RigidBodyTrack": "take", "MocapFormatError": "errors",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
