"""Which feasible samples around a demonstrated pose join its class, by straight SE(3) lines (paper Section
4.2), and the exploration of one pose: samples, feasibility, connected class. The feasible-sample ratio of
the pose is |that class| / |all samples of the pose|."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.core.tsr import TSR
from pipeline.learning.exploration.line_check import line_free
from pipeline.learning.exploration.sampling import ExplorationConfig, ExplorationScales, QueryChecker, draw_samples

__all__ = ["PoseExploration", "explore_pose", "connected_class"]


@dataclass(frozen=True)
class PoseExploration:
    samples: np.ndarray  # (k, 4, 4) in the reference frame
    feasible: np.ndarray  # (k,)
    connected: np.ndarray  # (k,) in the feasible connected class
    demo_feasible: bool
    n_checks: int

    @property
    def ratio(self) -> float:
        return float(self.connected.sum() / max(len(self.samples), 1))



def connected_class(chk: QueryChecker, Pw: list, Qw: list, demo_ok: bool, cfg: ExplorationConfig,
                     sc: ExplorationScales) -> np.ndarray:
    """Which graph nodes (0: the demonstrated pose, l >= 1: the feasible samples, world poses ``Pw``,
    ``Qw``) join the class of the demonstrated pose, or of the feasible node nearest to it when it
    collides, by straight SE(3) lines to one of their ``max_neighbors`` nearest members. Returns (nodes,)."""
    # pose metric for "nearest": translation + radius x rotation angle, all pairs at once
    quat, pos = np.asarray(Qw), np.asarray(Pw)
    D = (np.linalg.norm(pos[:, None] - pos[None], axis=2)
         + sc.radius_m * 2.0 * np.arccos(np.clip(np.abs(quat @ quat.T), 0.0, 1.0)))
    joined = np.zeros(len(Pw), dtype=bool)
    first = 0 if demo_ok else 1 + int(np.argmin(D[0, 1:]))
    joined[first] = True
    order = 1 + np.argsort(D[0, 1:], kind="stable")
    pending = [int(lk) for lk in order if not joined[lk]]
    mem = np.empty(len(Pw), dtype=np.int64)  # the class's nodes, in order of joining
    mem[0] = first
    cnt = 1
    kn = cfg.max_neighbors
    changed = True
    while pending and changed:
        changed = False
        rest = []
        for lk in pending:
            m = mem[:cnt]
            near = m if cnt <= kn else m[np.argsort(D[lk, m], kind="stable")[:kn]]
            qk, pk = Qw[lk], Pw[lk]
            if any(line_free(chk, Qw[M], Pw[M], qk, pk, sc.radius_m, sc.res_m) for M in near.tolist()):
                joined[lk] = True
                mem[cnt] = lk
                cnt += 1
                changed = True
            else:
                rest.append(lk)
        pending = rest
    return joined


def explore_pose(scene, T_world_ref, T_demo, pose_tsr: TSR, cfg: ExplorationConfig, sc: ExplorationScales,
                 rng: np.random.Generator, reachable=None, checker: QueryChecker | None = None) -> PoseExploration:
    """Explore around one demonstrated pose (Section 4.2): samples, their feasibility, and the class
    connected to the demonstrated pose. ``reachable(T_ref_obj) -> bool`` filters samples when given;
    ``checker`` (default: a :class:`QueryChecker` of ``scene``) answers the PyBullet queries."""
    chk = QueryChecker(scene) if checker is None else checker
    sm = draw_samples(chk, T_world_ref, T_demo, pose_tsr, cfg, sc, rng, reachable)
    demo_ok = not chk(sm.pw[0], sm.qw[0])
    connected = np.zeros(len(sm.samples), dtype=bool)
    fidx = np.flatnonzero(sm.feasible)
    if len(fidx):
        connected[fidx] = connected_class(chk, sm.pw, sm.qw, demo_ok, cfg, sc)[1:]
    return PoseExploration(samples=sm.samples, feasible=sm.feasible, connected=connected, demo_feasible=demo_ok,
                           n_checks=chk.n)
