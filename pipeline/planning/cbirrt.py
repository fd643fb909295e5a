"""Constrained bidirectional RRT (CBiRRT, Berenson, Srinivasa, Ferguson & Kuffner 2009; IJRR 2011).

RRT-Connect in joint space whose extensions step toward the target and project every new configuration
onto the active TSR constraints (:func:`project`); a projection that moves more than two steps, or an
extension that stops making progress, ends the extension. Both trees may have several roots (several start
or goal configurations), and a goal sampler may add goal roots during the search. Edges are checked by
:class:`EdgeChecker` (no object point moves more than half the tightest clearance between checks near
obstacles). Deterministic for a given generator.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Callable, Sequence

import numpy as np

from mocap_io.transforms import wrap_to_pi
from pipeline.planning.edges import EdgeChecker, PlanStats
from pipeline.planning.problem import PlanningProblem, joint_delta, object_pose, unwrap_path
from pipeline.planning.projection import ProjectionConfig, project

__all__ = ["CBiRRTConfig", "PlanStatus", "PlanResult", "Tree", "constrained_extend", "connect_trees", "grow_goals", "cbirrt"]


@dataclass(frozen=True)
class CBiRRTConfig:
    """The planner's hyper-parameters (Berenson et al., "Manipulation planning on constraint manifolds",
    ICRA 2009, for CBiRRT; Li & Berenson 2016 for the guided stages)."""

    step_rad: float = 0.1  # extension step, joint-space norm
    max_iters: int = 1_000_000  # iterations of one search before it gives up
    timeout_s: float = 60.0  # wall time of one search before it gives up
    goal_sample_prob: float = 0.05  # chance per iteration of asking the goal sampler for a new goal root
    bridge_sigma_rad: float = 0.25  # spread of the bridge test's second sample (planner 2)
    coarse_m: float = 0.02  # largest motion of any point between two collision checks far from obstacles
    shortcut_iters: int = 20  # constrained shortcut trials per stage
    shortcut_whole_first: bool = True  # the first shortcut trial joins the stage's two ends
    shortcut_min_gain: float = 0.02  # skip a shortcut trial whose best possible gain is at most this share
    task_space_in_tsr: bool = True  # bounded guiding stages grow in the object's pose space (task_space.py)
    demo_sample_prob: float = 0.5  # task-space targets near a demonstrated pose of the segment (task_space.py)
    demo_target_prob: float = 0.9  # stage targets (the next TSR) near the demonstrated entry into it
    ts_max_rot_rad: float = 0.15  # task-space targets rotate at most this far from their nearest node (rad)
    join_m: float = 0.003  # trees this close in position (m) ...
    join_rad: float = 0.1  # ... and rotation (rad) are joined by small joint-space steps
    # connecting the other tree in the task space: its node nearest in pose plus this (m) per radian of
    # joint-space distance, so it joins from a node in the same arm posture (a null-space swing of the arm
    # with the object in a millimetre passage almost always collides)
    join_posture_m_per_rad: float = 0.02
    # every bounded guiding TSR is widened by this in translation (m): a start or goal pose in a corner of its
    # box keeps room across the motion (docs/defaults.md)
    guiding_margin_m: float = 0.002
    exit_clearance_m: float = 0.003  # hand-over to/from a free segment: the object at least this clear
    target_clearance_frac: float = 0.3  # other stage targets: at least this fraction of the tightest clearance
    # a chain of guiding stages that has not reached the goal after this long (s) starts over from the start
    # (new entries into every TSR), with twice the budget each time; None: never (docs/defaults.md)
    restart_after_s: float | None = 45.0
    # tighter than the validation's 1e-3: joint-space interpolation between nodes drifts a little
    projection: ProjectionConfig = ProjectionConfig(tol=3e-4)


class PlanStatus(StrEnum):
    """How a planning call ended. A ``StrEnum``: its members compare equal to, and print as, their values."""

    SUCCESS = "success"
    FAILURE = "failure"
    NOT_APPLICABLE = "not_applicable"  # the method may violate the task's hard requirement (Table 1's N/A)


@dataclass(frozen=True)
class PlanResult:
    """``status`` a :class:`PlanStatus`; ``path`` (N, dof) or None; ``reason`` on failure.
    ``edge_constraints`` (N-1 tuples of TSRs) are the constraints each edge was planned with; ``method``
    the planner's :class:`~pipeline.planning.api.Method` value."""

    status: PlanStatus
    path: np.ndarray | None
    time_s: float
    stats: dict = field(default_factory=dict)
    reason: str = ""
    edge_constraints: tuple | None = None
    method: str = ""


class Tree:
    """Configurations with parent links; a root has parent -1."""

    def __init__(self, roots: Sequence[np.ndarray]):
        self.Q: list[np.ndarray] = []
        self.parent: list[int] = []
        self._arr = None
        for r in roots:
            self.add(np.asarray(r, dtype=float), -1)

    def add(self, q: np.ndarray, parent: int) -> int:
        self.Q.append(q)
        self.parent.append(parent)
        return len(self.Q) - 1

    def nearest(self, q: np.ndarray, continuous: np.ndarray | None = None) -> int:
        if self._arr is None or len(self._arr) != len(self.Q):
            n = len(self.Q)
            if self._arr is None or n > len(self._arr) * 2 or n < len(self._arr):
                self._arr = np.array(self.Q)
            else:
                self._arr = np.vstack([self._arr, np.array(self.Q[len(self._arr):])])
        d = self._arr - q
        if continuous is not None and np.any(continuous):
            d[:, continuous] = wrap_to_pi(d[:, continuous])
        return int(np.argmin(np.sum(d ** 2, axis=1)))

    def path_to(self, i: int) -> list[np.ndarray]:
        out = []
        while i != -1:
            out.append(self.Q[i])
            i = self.parent[i]
        return out[::-1]

    def __len__(self) -> int:
        return len(self.Q)


def constrained_extend(problem: PlanningProblem, edges: EdgeChecker, tree: Tree, i: int, q_target: np.ndarray,
                       cons: tuple, cfg: CBiRRTConfig, connect: bool) -> tuple[int, bool]:
    """From node i toward q_target: one step (or, with ``connect``, until reached or stuck), each new
    configuration projected onto ``cons`` and its edge checked. Returns (last node, reached)."""
    st = edges.stats
    q = tree.Q[i]
    q_target = q + joint_delta(problem.robot, q, q_target)  # the same target, the short way round
    while True:
        d = q_target - q
        dist = float(np.linalg.norm(d))
        if dist < 1e-6:
            return i, True
        q_new = q_target.copy() if dist <= cfg.step_rad else q + d * (cfg.step_rad / dist)
        if cons:
            # the straight joint line between two projected nodes drifts off the constraint: halve the step
            # until the midpoint stays within half the tolerance (the validator checks every point)
            for _ in range(4):
                with st.timed("projection"):
                    qp = project(problem, q_new, cons, cfg.projection)
                if qp is None or np.linalg.norm(qp - q_new) > 2 * cfg.step_rad:
                    return i, False
                T_mid = object_pose(problem, (q + qp) / 2)
                if max(c.distance(T_mid) for c in cons) <= 0.5 * problem.constraint_tol:
                    break
                q_new = q + (qp - q) / 2
            else:
                return i, False
            q_new = qp
        if float(np.linalg.norm(q_target - q_new)) >= dist - 1e-6:
            return i, False  # the projection undid the step: no progress
        if not edges.free(q, q_new):
            return i, False
        i = tree.add(q_new, i)
        q = q_new
        if float(np.linalg.norm(q_target - q)) < 1e-6:
            return i, True
        if not connect:
            return i, False


def grow_goals(G, S, goal_sampler, cfg: CBiRRTConfig, rng: np.random.Generator, st) -> bool:
    """Keep sampling goal roots during the search (always while the goal tree is empty); False when there
    is still no goal to grow toward."""
    if goal_sampler is not None and (len(G) == 0 or rng.random() < cfg.goal_sample_prob):
        with st.timed("goal_sampling"):
            g = goal_sampler(rng, S)
        if g is not None:
            G.add(np.asarray(g, dtype=float), -1)
    return len(G) > 0


def connect_trees(problem: PlanningProblem, edges: EdgeChecker, starts: Sequence[np.ndarray],
                  goals: Sequence[np.ndarray], cons: tuple, cfg: CBiRRTConfig, rng: np.random.Generator,
                  deadline: float, sample: Callable[[np.random.Generator, Tree], np.ndarray | None],
                  goal_sampler: Callable[[np.random.Generator, Tree], np.ndarray | None] | None = None,
                  ) -> tuple[list[np.ndarray] | None, dict]:
    """The CBiRRT loop between a start tree and a goal tree (both may have several roots, the goal sampler
    adds goal roots while searching). Returns (path from a start root to a goal root, info)."""
    st = edges.stats
    S, G = Tree(starts), Tree(goals)
    A, B, a_is_start = S, G, True
    it = 0
    while it < cfg.max_iters and time.perf_counter() < deadline:
        it += 1
        if not grow_goals(G, S, goal_sampler, cfg, rng, st):
            continue
        with st.timed("sampling"):
            q_rand = sample(rng, A)
        if q_rand is None:
            continue
        cont = np.asarray(problem.robot.continuous, dtype=bool)
        with st.timed("tree_nearest"):
            ia = A.nearest(q_rand, cont)
        ia, _ = constrained_extend(problem, edges, A, ia, q_rand, cons, cfg, connect=True)
        with st.timed("tree_nearest"):
            ib = B.nearest(A.Q[ia], cont)
        ib, reached = constrained_extend(problem, edges, B, ib, A.Q[ia], cons, cfg, connect=True)
        if reached:
            pa, pb = A.path_to(ia), B.path_to(ib)
            path = pa + pb[::-1][1:] if a_is_start else pb + pa[::-1][1:]
            return list(unwrap_path(problem.robot, path)), {"iterations": it, "tree_sizes": [len(S), len(G)]}
        A, B, a_is_start = B, A, not a_is_start
    return None, {"iterations": it, "tree_sizes": [len(S), len(G)]}


def uniform_sampler(problem: PlanningProblem):
    lo, hi = problem.robot.lower, problem.robot.upper
    return lambda rng, tree: rng.uniform(lo, hi)


def cbirrt(problem: PlanningProblem, rng: np.random.Generator, cfg: CBiRRTConfig = CBiRRTConfig(),
           constraints: tuple | None = None) -> PlanResult:
    """Plain CBiRRT from ``problem.q_start`` to any of ``problem.q_goals`` under ``constraints`` (default:
    the problem's constraints), with uniform random configurations."""
    t0 = time.perf_counter()
    stats = PlanStats()
    edges = EdgeChecker(problem, coarse_m=cfg.coarse_m, stats=stats)
    cons = problem.constraints if constraints is None else tuple(constraints)
    path, info = connect_trees(problem, edges, [problem.q_start], list(problem.q_goals), cons, cfg, rng,
                               t0 + cfg.timeout_s, uniform_sampler(problem))
    stats_d = {**info, **stats.to_dict()}
    if path is None:
        return PlanResult(PlanStatus.FAILURE, None, time.perf_counter() - t0, stats_d,
                          f"no connection within {info['iterations']} iterations / {cfg.timeout_s:.0f} s")
    return PlanResult(PlanStatus.SUCCESS, np.array(path), time.perf_counter() - t0, stats_d,
                      edge_constraints=tuple([cons] * (len(path) - 1)))
