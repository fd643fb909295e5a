"""The guiding chain (Li & Berenson 2016, Section 4.4, as the planner uses it): the legs it plans, one per
guided segment, each under its constraints until the object reaches the next segment's TSR.

Segment i's TSR holds from the moment the object enters it until a configuration in segment i+1's TSR is
reached; while crossing from TSR i to TSR i+1 the active constraint is their union, so the path never leaves
the demonstrated corridor, even when the two boxes (each in its own RVD frame) barely overlap. A free segment
(None) constrains nothing but the pose constraint, or under the ``passage`` scope
(:mod:`pipeline.core.pose_scope`) only the constraints kept outside the passage; the leg into a passage then
ends on a pose that keeps the pose constraint, where the guided legs take it over."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.core.tsr import TSR, TSRSet

__all__ = ["ChainLeg", "chain_legs", "dilated"]


@dataclass(frozen=True)
class ChainLeg:
    """One leg of the chain: plan under ``cons`` until a configuration whose object pose is in ``target``
    (None: the task's goal configurations); ``prefer`` is the region the target samples should also be in
    (the overlap with the current segment's TSR). ``segment`` indexes the guiding TSRs."""

    segment: int
    cons: tuple
    target: object | None = None
    prefer: object | None = None
    region: object | None = None  # the guiding region of this stage (a TSR or a union), None when free
    exit_clearance: bool = False  # target samples must be clear of the scene (the hand-over to/from a free segment)
    toward_goal: bool = False  # target rotations near the goal's (no free segment left to turn the object in)
    pose: tuple = ()  # the orientation constraints of ``cons`` (the pose constraint, or what holds outside it)
    target_cons: tuple = ()  # constraints the target samples keep beyond ``cons`` (the pose, entering a passage)

    @property
    def name(self) -> str:
        return f"segment {self.segment}" + ("" if self.target is None else f" -> {self.segment + 1}")


def dilated(t: TSR, margin_m: float) -> TSR:
    """``t`` with its translation bounds widened by ``margin_m`` on every side (rotation bounds kept)."""
    if margin_m <= 0:
        return t
    B = np.array(t.Bw, dtype=float)
    B[:3, 0] -= margin_m
    B[:3, 1] += margin_m
    return TSR(t.T0_w, t.Tw_e, B)


def chain_legs(guiding, pose: tuple, exit_margin_m: float = 0.0, outside: tuple | None = None) -> list[ChainLeg]:
    """The legs of the chain for the ordered guiding TSRs (world frame, None = free) and the pose
    constraints ``pose``, which hold on the guided legs, and on the free legs too unless ``outside`` gives
    what holds there instead (the ``passage`` scope). Where a bounded segment hands over to a free one, its
    TSR is widened by ``exit_margin_m`` for that leg: the segment's box ends where the demonstration's
    feasible ratio changed, which can be a millimetre past the end of the passage, too close to the scene
    for the hand-over's clearance (remove_nut learned with seed 3: no target clear by 3 mm in 180 s)."""
    pose = tuple(pose)
    free = pose if outside is None else tuple(outside)
    entry = () if outside is None else pose  # a free leg into a passage ends where the pose constraint holds
    g = list(guiding)
    if not g:
        return [ChainLeg(0, pose, pose=pose)]
    out = []
    for i, t in enumerate(g):
        tg = all(x is not None for x in g[i + 1:])
        if i == len(g) - 1:
            own = pose if t is not None else free
            out.append(ChainLeg(i, own + ((t,) if t is not None else ()), region=t, toward_goal=True, pose=own))
        elif t is None and g[i + 1] is None:
            continue
        elif t is None:
            out.append(ChainLeg(i, free, target=g[i + 1], exit_clearance=True, toward_goal=tg, pose=free,
                                target_cons=entry))
        elif g[i + 1] is None:
            # leave TSR i where the object is clear of the scene: the free segment's planner starts there
            tx = dilated(t, exit_margin_m)
            out.append(ChainLeg(i, pose + (tx,), target=tx, region=tx, exit_clearance=True, pose=pose))
        else:
            u = TSRSet((t, g[i + 1]))
            out.append(ChainLeg(i, pose + (u,), target=g[i + 1], prefer=t, region=u, toward_goal=tg, pose=pose))
    return out
