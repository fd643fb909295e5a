"""The importer's result: rigid-body pose tracks in our world convention (metres, Z-up, xyzw)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mocap_io.transforms import pose_from_pq

__all__ = ["RigidBodyTrack", "TakeMetadata", "Take"]


@dataclass(frozen=True)
class RigidBodyTrack:
    """One rigid body's pose over the exported frames.

    ``times_s`` (N,) take time in seconds (the file's own time column, see ``TakeMetadata.time_source``); ``positions_m`` (N, 3)
    and ``quaternions_xyzw`` (N, 4) in the Z-up world, NaN where ``valid`` (N,) is False
    (occluded: never invented). ``mean_marker_error_m`` (N,) when the file has it, else NaN.
    """

    name: str
    frames: np.ndarray
    times_s: np.ndarray
    positions_m: np.ndarray
    quaternions_xyzw: np.ndarray
    valid: np.ndarray
    mean_marker_error_m: np.ndarray
    body_id: str = ""

    def __post_init__(self) -> None:
        n = len(self.times_s)
        for name, arr, shape in (("positions_m", self.positions_m, (n, 3)),
                                 ("quaternions_xyzw", self.quaternions_xyzw, (n, 4)),
                                 ("valid", self.valid, (n,)), ("frames", self.frames, (n,))):
            if np.shape(arr) != shape:
                raise ValueError(f"RigidBodyTrack {self.name!r}: {name} has shape {np.shape(arr)}, expected {shape}")

    @property
    def tracked_fraction(self) -> float:
        return float(np.mean(self.valid)) if len(self.valid) else 0.0

    @property
    def longest_gap_frames(self) -> int:
        """Longest run of consecutive invalid frames."""
        gaps = np.diff(np.concatenate([[-1], np.flatnonzero(self.valid), [len(self.valid)]])) - 1
        return int(gaps.max()) if len(gaps) else 0

    @property
    def longest_gap_s(self) -> float:
        """Longest time without a tracked frame: from the last tracked frame before a gap to the first one
        after it, less one frame period (0 when nothing is missing)."""
        idx = np.flatnonzero(self.valid)
        t = self.times_s
        if len(t) < 2:
            return 0.0
        dt = float(np.median(np.diff(t)))
        if not len(idx):
            return float(t[-1] - t[0] + dt)
        edges = np.concatenate([[t[0] - dt], t[idx], [t[-1] + dt]])
        return float(max(np.max(np.diff(edges)) - dt, 0.0))

    def poses(self) -> np.ndarray:
        """(N, 4, 4) poses ``T_world_body``; NaN where occluded."""
        T = np.full((len(self.times_s), 4, 4), np.nan)
        if np.any(self.valid):
            T[self.valid] = pose_from_pq(self.positions_m[self.valid], self.quaternions_xyzw[self.valid])
        return T


@dataclass(frozen=True)
class TakeMetadata:
    """What the export says about itself. Rates in Hz; ``units`` is the file's length unit."""

    format: str
    version: str = ""
    take_name: str = ""
    capture_rate_hz: float = float("nan")
    export_rate_hz: float = float("nan")
    units: str = "m"
    units_source: str = "file"  # "file", "argument" or "heuristic: ..."
    rotation_type: str = "Quaternion"
    up_axis: str = "z"  # the up axis of the source world (converted to Z-up on import)
    start_frame: int = 0
    capture_start_time: str = ""
    source_path: str = ""
    frozen_runs: tuple = ()  # (body, first_frame, n_frames) of exactly repeated poses
    notes: tuple = ()  # what the reader found and did, one line each
    warnings: tuple = ()  # what changed the data (dropped repeats, renamed bodies), one line each
    time_source: str = ""  # where the times come from


@dataclass(frozen=True)
class Take:
    """A mocap take: rigid bodies by name (insertion order = file order) and metadata."""

    bodies: dict = field(default_factory=dict)
    metadata: TakeMetadata = field(default_factory=lambda: TakeMetadata(format="unknown"))
    markers: dict = field(default_factory=dict)  # name -> (N, 3) positions in metres, Z-up

    def body(self, name: str) -> RigidBodyTrack:
        try:
            return self.bodies[name]
        except KeyError:
            raise KeyError(
                f"rigid body {name!r} is not in {self.metadata.source_path or 'the take'}; "
                f"bodies: {', '.join(self.bodies) or '(none)'}") from None

    @property
    def body_names(self) -> list[str]:
        return list(self.bodies)
