"""The learned constraints (:class:`LearnedConstraints`), as the planner uses them and ``learned.json``
keeps them, and the guiding chain of each further demonstration (:class:`GuidingChain`)."""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mocap_io.atomic import atomic_write_text
from pipeline.core.tsr import TSR, tsr_from_dict, tsr_to_dict

__all__ = ["LearnedConstraints", "GuidingChain", "load_learned", "UNBOUNDED"]

#: the pose constraint when there is none: every orientation
UNBOUNDED = TSR(np.eye(4), np.eye(4), np.array([[-np.inf, np.inf]] * 6))


def _chain_to_dict(guiding_ref) -> list:
    return [{"segment": list(s), "tsr": None if t is None else tsr_to_dict(t)} for s, t in guiding_ref]


def _chain_from_dict(d) -> tuple:
    return tuple((tuple(g["segment"]), None if g["tsr"] is None else tsr_from_dict(g["tsr"])) for g in d)


@dataclass(frozen=True)
class GuidingChain:
    """The guiding chain learned from one further demonstration (Section 4.4 on its own exploration):
    ``guiding_ref`` as in :class:`LearnedConstraints`, its demonstrated poses (N, 4, 4) in the reference
    frame, their times and feasible-sample ratios, and where it came from."""

    source: str
    guiding_ref: tuple
    T_ref_obj: np.ndarray
    times_s: np.ndarray
    ratios: np.ndarray

    def to_dict(self) -> dict:
        return {"source": self.source, "guiding_ref": _chain_to_dict(self.guiding_ref),
                "demonstrated_poses": [T.tolist() for T in self.T_ref_obj], "times_s": self.times_s.tolist(),
                "ratios": self.ratios.tolist()}

    @staticmethod
    def from_dict(d: dict) -> "GuidingChain":
        return GuidingChain(d["source"], _chain_from_dict(d["guiding_ref"]), np.array(d["demonstrated_poses"]),
                            np.array(d["times_s"]), np.array(d["ratios"]))


@dataclass(frozen=True)
class LearnedConstraints:
    """What the planner needs, each field in the frame its name gives.

    ``pose_constraint_world`` is the object's orientation constraint in the world frame (Section 4.1: the
    orientations the demonstration held, measured against gravity). ``guiding_ref[i]`` is
    ``((start, end), TSR or None)`` for segment i, its TSR in the reference object's frame (Section 4.4;
    None: a free segment); place it in the world with ``tsr.in_frame(T_world_ref)``. ``T_ref_obj`` holds
    the demonstrated object poses in the reference frame (N, 4, 4), ``ratios`` the feasible-sample ratio of
    each (Section 4.2), ``smoothed`` and ``staircase`` the segmentation's fits (Section 4.3).

    Learned from several demonstrations, the pose constraint keeps only the bounds all of them support
    (one box over all their orientations), the fields above are the first demonstration's, and
    ``alternatives`` holds the guiding chain of each other one; the planner takes the chain whose ends lie
    nearest the task's start and goal (:meth:`chains`)."""

    task: str
    pose_constraint_world: TSR
    segments: tuple
    ratios: np.ndarray
    smoothed: np.ndarray
    staircase: np.ndarray
    guiding_ref: tuple
    times_s: np.ndarray
    timings_s: dict
    T_ref_obj: np.ndarray  # the demonstrated poses used (N, 4, 4)
    meta: dict = field(default_factory=dict)
    clearance_m: float | None = None  # the tightest clearance along the demonstration (tasks.clearance)
    alternatives: tuple = ()  # GuidingChain of each further demonstration

    def chains(self) -> tuple[GuidingChain, ...]:
        """The first demonstration's chain, then each further one's."""
        first = GuidingChain(str(self.meta.get("source", "demonstration 1")), self.guiding_ref, self.T_ref_obj,
                             self.times_s, self.ratios)
        return (first,) + tuple(self.alternatives)

    def to_dict(self) -> dict:
        return {"task": self.task, "pose_constraint_world": tsr_to_dict(self.pose_constraint_world),
                "segments": [list(s) for s in self.segments], "ratios": self.ratios.tolist(),
                "smoothed": self.smoothed.tolist(), "staircase": self.staircase.tolist(),
                "guiding_ref": _chain_to_dict(self.guiding_ref),
                "times_s": self.times_s.tolist(), "timings_s": self.timings_s,
                "demonstrated_poses": [T.tolist() for T in self.T_ref_obj], "meta": self.meta,
                "clearance_m": self.clearance_m, "alternatives": [c.to_dict() for c in self.alternatives]}

    def save(self, path) -> Path:
        return atomic_write_text(path, json.dumps(self.to_dict(), indent=1))


def load_learned(path) -> LearnedConstraints:
    """A ``learned.json`` as :meth:`LearnedConstraints.save` writes it (files written before the fields
    named their frames, with the keys ``pose_constraint`` and ``guiding``, are read too)."""
    d = json.loads(Path(path).read_text())
    return LearnedConstraints(
        task=d["task"], pose_constraint_world=tsr_from_dict(d.get("pose_constraint_world", d.get("pose_constraint"))),
        segments=tuple(tuple(s) for s in d["segments"]), ratios=np.array(d["ratios"]),
        smoothed=np.array(d["smoothed"]), staircase=np.array(d["staircase"]),
        guiding_ref=_chain_from_dict(d.get("guiding_ref", d.get("guiding"))),
        times_s=np.array(d["times_s"]), timings_s=d["timings_s"], T_ref_obj=np.array(d["demonstrated_poses"]),
        meta=d.get("meta", {}), clearance_m=d.get("clearance_m"),
        alternatives=tuple(GuidingChain.from_dict(c) for c in d.get("alternatives", ())))
