"""Shortcutting that keeps every constraint: random shortcuts re-run the constrained extension between two
configurations of a path and keep the detour when it is shorter."""
from __future__ import annotations

import time

import numpy as np

from pipeline.planning.cbirrt import CBiRRTConfig, Tree, constrained_extend
from pipeline.planning.edges import EdgeChecker
from pipeline.planning.problem import PlanningProblem, object_pose
from pipeline.planning.task_space import PoseTree, ts_extend

__all__ = ["shortcut", "path_length"]


def path_length(path) -> float:
    P = np.asarray(path)
    return float(np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1))) if len(P) > 1 else 0.0


def shortcut(problem: PlanningProblem, edges: EdgeChecker, path: list, cons: tuple, cfg: CBiRRTConfig,
             rng: np.random.Generator, deadline: float, task_space: bool = False) -> list:
    """Random shortcuts that keep the constraints: the constrained extension (projection and edge checks;
    in the task space with ``task_space``, as the stage was planned) is re-run from path[i] toward
    path[j]; the detour is replaced when the extension reaches path[j] exactly and is shorter in joint
    space."""
    path = list(path)
    for it in range(cfg.shortcut_iters):
        if len(path) < 3 or time.perf_counter() > deadline:
            break
        if it == 0 and cfg.shortcut_whole_first:  # a free stage's whole detour often goes in one piece
            i, j = 0, len(path) - 1
        else:
            i, j = sorted(rng.choice(len(path), 2, replace=False).tolist())
        if j - i < 2:
            continue
        # any replacement is at least as long as the straight joint-space line, so a detour within
        # ``cfg.shortcut_min_gain`` of it cannot shrink enough to pay for the (costly, in a passage) re-run
        old_len = path_length(path[i:j + 1])
        if old_len - float(np.linalg.norm(np.asarray(path[j]) - np.asarray(path[i]))) <= cfg.shortcut_min_gain * old_len:
            edges.stats.counts["shortcut_skipped"] += 1
            continue
        with edges.stats.timed("shortcut"):
            new = _shortcut_detour(problem, edges, path[i], path[j], old_len, cons, cfg, task_space)
        if new is not None:
            path = path[:i] + new + path[j + 1:]
    return path


class _EdgeLog:
    """Stands in for the edge checker during a shortcut's extension: every edge is taken as free and kept,
    to be checked once the detour is known to be shorter (:func:`_shortcut_detour`)."""

    def __init__(self, edges: EdgeChecker):
        self.stats = edges.stats
        self.edges: list = []

    def free(self, q0: np.ndarray, q1: np.ndarray) -> bool:
        self.edges.append((q0, q1))
        return True


def _extend_to(problem: PlanningProblem, edges, q_from, q_to, cons: tuple, cfg: CBiRRTConfig, task_space: bool):
    """The constrained extension (in the task space with ``task_space``) from q_from toward q_to: (detour or
    None when it does not reach q_to exactly)."""
    if task_space:
        tree = PoseTree(problem, [q_from])
        k, reached = ts_extend(problem, edges, tree, 0, object_pose(problem, q_to), q_to, cons, cfg, connect=True)
    else:
        tree = Tree([q_from])
        k, reached = constrained_extend(problem, edges, tree, 0, q_to, cons, cfg, connect=True)
    if not reached:
        return None
    new = tree.path_to(k)
    return new if np.array_equal(new[-1], q_to) else None


def _shortcut_detour(problem: PlanningProblem, edges: EdgeChecker, q_from, q_to, old_len: float, cons: tuple,
                     cfg: CBiRRTConfig, task_space: bool):
    """The detour from q_from to q_to that replaces a stretch of length ``old_len``, or None.

    The extension's steps depend on its projections, not on its edge checks (an edge in collision only ends
    it), so it runs first with every edge taken as free, and the edges are checked, in order, only for a
    detour that reaches q_to and is shorter (a third of the detours that reach are not). An edge in
    collision before the last one is where the checked extension would have stopped: no detour. At the
    last one the checked extension might have gone on (the task-space extension's null-space join tries
    again), so it is run as before. Same detours as checking every edge on the way."""
    log = _EdgeLog(edges)
    new = _extend_to(problem, log, q_from, q_to, cons, cfg, task_space)
    if new is None or path_length(new) >= old_len - 1e-9:
        return None
    for n, (q0, q1) in enumerate(log.edges):
        if not edges.free(q0, q1):
            if n < len(log.edges) - 1:
                return None
            new = _extend_to(problem, edges, q_from, q_to, cons, cfg, task_space)
            return new if new is not None and path_length(new) < old_len - 1e-9 else None
    return new
