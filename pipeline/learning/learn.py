"""``learn``: demonstration -> pose constraint, exploration, segmentation, guiding TSRs (Sections 4.1-4.4)."""
from __future__ import annotations

import json
import logging
import time
from dataclasses import asdict, dataclass

import numpy as np

from pipeline.core.bullet import pb
from tasks import build_scene
from tasks.clearance import ClearanceEstimate, DemoContact, demo_contact, tightest_clearance
from pipeline.learning.constraints import UNBOUNDED, GuidingChain, LearnedConstraints, load_learned
from pipeline.learning.demonstration import Demonstration, steadiest_point
from pipeline.core.errors import DemonstrationError, LearningError
from pipeline.learning.exploration import ExplorationConfig, ExplorationWorkers, explore
from pipeline.learning.guiding import GuidingConfig, guiding_tsr
from pipeline.learning.pose_constraint import RVDConfig, learn_pose_constraint
from pipeline.learning.pose_evidence import EvidenceConfig, narrow_mask, pose_evidence
from pipeline.learning.segmentation import segment
from pipeline.core.tsr import TSR

# LearnedConstraints, GuidingChain and load_learned live in pipeline.learning.constraints; named here too,
# where the stage that makes them is
__all__ = ["LearnConfig", "LearnedConstraints", "GuidingChain", "learn", "load_learned", "demo_clearance",
           "learned_clearance_m", "examine_demonstration", "misplaced_message"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class LearnConfig:
    """Defaults are the paper's: K_max = 5, T = 500, alpha = pi/4, epsilon = 0.05."""

    k_max: int = 5
    tv_lambda: float = 0.5
    rel_improvement: float = 0.01  # the 1 % rule
    pose_constraint: bool = True  # False: no orientation constraint (e.g. to compare)
    rvd: RVDConfig = RVDConfig()
    exploration: ExplorationConfig = ExplorationConfig()
    guiding: GuidingConfig = GuidingConfig()
    evidence: EvidenceConfig = EvidenceConfig()


def learn(task, demo: Demonstration, cfg: LearnConfig = LearnConfig(), rng: np.random.Generator | None = None,
          progress=None, more: tuple = ()) -> LearnedConstraints:
    """Learn the pose constraint and the guiding TSRs of ``task`` from ``demo`` (and the further
    demonstrations ``more``). Same rng seed, same result (whatever the number of exploration workers).

    Several demonstrations: the pose constraint is one Random Volume Descent over all their orientations,
    so it keeps only the bounds every one of them supports (a second demonstration that turns the wheel
    on its axle frees that turn; two that keep the cup upright keep it). Each demonstration is explored
    under it and gives its own guiding chain; ``alternatives`` holds the further ones."""
    if rng is None:
        raise LearningError("learn() needs an explicit numpy.random.Generator (rng=np.random.default_rng(seed))")
    demos = (demo,) + tuple(more)
    timings = {}
    t_start = time.perf_counter()
    with ExplorationWorkers(task, cfg.exploration) as workers:
        # the pose constraint (numpy) in a helper while this process measures the clearance (PyBullet), with
        # the generator's state handed back: the same draws as one after the other
        R_world = np.einsum("ij,njk->nik", task.T_world_ref[:3, :3],
                            np.concatenate([d.T_ref_obj[:, :3, :3] for d in demos]))
        pose_job = workers.run(_pose_constraint_job, R_world, rng, cfg.rvd) if cfg.pose_constraint else None
        workers.warm_up()
        t0 = time.perf_counter()
        clear, contact = _examine_all(task, demos, workers.scene)
        timings["clearance"] = time.perf_counter() - t0
        pose, timings["pose_constraint"] = UNBOUNDED, 0.0
        if pose_job is not None:
            pose, rng.bit_generator.state, timings["pose_constraint"] = pose_job.result()
        runs = [_explore_one(task, d, pose, clear, cfg, rng, workers, progress if k == 0 else None, timings)
                for k, d in enumerate(demos)]
        t0 = time.perf_counter()
        evidence = _evidence(task, workers.scene, demo, pose, runs[0][1].ratios, runs[0][2].segments, cfg)
        timings["pose_evidence"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    chains = [_guiding_chain(ex, sg.segments, d.T_ref_obj, rng, cfg.guiding) for d, (_, ex, sg) in zip(demos, runs)]
    timings["guiding"] = time.perf_counter() - t0
    timings["total"] = time.perf_counter() - t_start  # wall time: the pose constraint ran beside the clearance
    seed, ex, seg = runs[0]
    meta = {"seed_exploration": seed, "n_checks": sum(r[1].n_checks for r in runs), "clearance": clear.as_dict(),
            "demo_contact": contact.as_dict(), "pose_evidence": [b.as_dict() for b in evidence],
            "exploration_wall_s": ex.wall_time_s, "exploration_processes": ex.n_processes, "k": seg.k, "source": demo.source,
            "demonstrations": [d.source for d in demos], "config": json.loads(json.dumps(asdict(cfg), default=float))}
    alternatives = tuple(GuidingChain(d.source, c, d.T_ref_obj, d.times_s, r[1].ratios)
                         for d, c, r in zip(demos[1:], chains[1:], runs[1:]))
    return LearnedConstraints(task=task.name, pose_constraint_world=pose, segments=seg.segments, ratios=ex.ratios,
                              smoothed=seg.smoothed, staircase=seg.staircase, guiding_ref=chains[0],
                              times_s=demo.times_s, timings_s=timings, T_ref_obj=demo.T_ref_obj, meta=meta,
                              clearance_m=clear.clearance_m, alternatives=alternatives)


def _examine_all(task, demos, scene) -> tuple[ClearanceEstimate, DemoContact]:
    """The tightest clearance over every demonstration, and the first one's contact; a demonstration
    inside the geometry is refused, and the first must reach a start or goal in a narrow place (the
    others may show the passage elsewhere: at another stud)."""
    found = []
    for k, d in enumerate(demos):
        clear, contact = examine_demonstration(task, d.T_ref_obj, scene=scene)
        if contact.misplaced:
            raise DemonstrationError(("" if k == 0 else f"{d.source}: ") + misplaced_message(task, contact))
        if k == 0:
            _require_reach_of_tight_ends(task, d.T_ref_obj, clear)
        found.append((clear, contact))
    return min((f[0] for f in found), key=lambda c: c.clearance_m), found[0][1]


def _explore_one(task, demo: Demonstration, pose: TSR, clear: ClearanceEstimate, cfg: LearnConfig,
                 rng: np.random.Generator, workers, progress, timings: dict) -> tuple:
    """(exploration seed, exploration, segmentation) of one demonstration (Sections 4.2-4.3)."""
    t0 = time.perf_counter()
    seed = int(rng.integers(2 ** 31))
    ex = explore(task, demo.T_ref_obj, pose, clear.clearance_m, cfg.exploration, seed=seed, progress=progress,
                 workers=workers)
    timings["exploration"] = timings.get("exploration", 0.0) + time.perf_counter() - t0
    t0 = time.perf_counter()
    seg = segment(ex.ratios, cfg.tv_lambda, cfg.k_max, cfg.rel_improvement)
    timings["segmentation"] = timings.get("segmentation", 0.0) + time.perf_counter() - t0
    _require_passage(task, ex.ratios, seg.segments, cfg.guiding.epsilon)
    return seed, ex, seg


def _guiding_chain(ex, segments, T_ref_demo: np.ndarray, rng: np.random.Generator, cfg: GuidingConfig) -> tuple:
    """((start, end), guiding TSR or None) per segment (Section 4.4): a TSR fitted to the segment's
    demonstrated poses (or their feasible stand-ins) and its connected samples where the mean feasible
    ratio is at most 1 - epsilon, None (free) elsewhere; adjacent TSRs share their hand-over pose."""
    guiding, stand_in = [], {}
    for (s, e) in segments:
        if _is_free(ex.ratios, s, e, cfg.epsilon):
            guiding.append(((s, e), None))
            continue
        core, conn, allS = [], [], []
        for i in range(s, e):
            pe = ex.poses[i]
            stand_in[i] = _stand_in(pe, T_ref_demo[i])
            core.append(stand_in[i])
            conn.append(pe.samples[pe.connected])
            allS.append(pe.samples)
        guiding.append(((s, e), guiding_tsr(np.array(core), np.concatenate(conn), np.concatenate(allS), rng, cfg)))
    return tuple(_overlap_at_handovers(guiding, stand_in))


def _is_free(ratios: np.ndarray, s: int, e: int, epsilon: float) -> bool:
    """Is segment [s, e) free (mean feasible ratio above 1 - epsilon, Section 4.4): no guiding TSR?"""
    return float(np.mean(ratios[s:e])) > 1.0 - epsilon


def _evidence(task, scene, demo: Demonstration, pose: TSR, ratios: np.ndarray, segments, cfg: LearnConfig) -> tuple:
    """The evidence for each bound of the pose constraint (:mod:`pipeline.learning.pose_evidence`), probed
    at the demonstrated poses of the segments that will be guided."""
    narrow = narrow_mask(len(ratios), [(s, e) for s, e in segments if not _is_free(ratios, s, e, cfg.guiding.epsilon)])
    T_world = np.einsum("ij,njk->nik", task.T_world_ref, demo.T_ref_obj)
    ev = pose_evidence(scene.object_in_collision, T_world, pose, narrow, cfg.evidence)
    for b in ev:
        log.info("%s: the pose constraint's %s bound [%.1f, %.1f] deg: turned %.0f deg past it, the object "
                 "collides at %.0f %% of the passage's poses and %s of the others: %s", task.name, b.dim, b.lo_deg,
                 b.hi_deg, b.probe_deg, 100 * b.passage_infeasible_share,
                 "none" if b.outside_infeasible_share is None else f"{100 * b.outside_infeasible_share:.0f} %",
                 b.source)
    return ev


def _pose_constraint_job(R_world: np.ndarray, rng: np.random.Generator, rvd: RVDConfig) -> tuple:
    """The pose constraint, the generator's state after it and the seconds it took (a helper's job)."""
    t0 = time.perf_counter()
    pose = learn_pose_constraint(R_world, rng, rvd)
    return pose, rng.bit_generator.state, time.perf_counter() - t0


def _stand_in(pe, T_demo: np.ndarray) -> np.ndarray:
    """The demonstrated pose, or where it collides, its nearest feasible connected sample."""
    if pe.demo_feasible or not pe.connected.any():
        return T_demo
    c = pe.samples[pe.connected]
    return c[int(np.argmin(np.linalg.norm(c[:, :3, 3] - T_demo[:3, 3], axis=1)))]


def _overlap_at_handovers(guiding: list, stand_in: dict) -> list:
    """Adjacent guiding TSRs both contain the pose where one segment hands over to the next (of the last
    pose of the one and the first of the other, the one nearer both TSRs), so a path can always pass from
    one to the next: each TSR is fitted to its own segment's poses, and a demonstration that turns the
    object fast at a boundary (a nut spun while it comes off) can leave the two apart in rotation."""
    w = np.r_[1.0, 1.0, 1.0, 0.01, 0.01, 0.01]  # 1 mm counts as much as 0.1 rad
    out = list(guiding)
    for k in range(len(out) - 1):
        ((s0, e0), a), ((s1, e1), b) = out[k], out[k + 1]
        if a is None or b is None:
            continue
        cands = [stand_in[e0 - 1], stand_in[s1]]
        cost = [float(np.abs(w * a.displacement(T)).sum() + np.abs(w * b.displacement(T)).sum()) for T in cands]
        H = cands[int(np.argmin(cost))]
        a2, b2 = a.extended_to(H), b.extended_to(H)
        if a2 is not a or b2 is not b:
            with np.errstate(invalid="ignore"):  # unbounded dimensions: inf - inf
                grow = [np.nan_to_num(t2.Bw - t.Bw).round(4).tolist() for t, t2 in ((a, a2), (b, b2))]
            log.info("guiding TSRs %d and %d widened to share their hand-over pose: %s and %s (m, rad)", k, k + 1,
                     grow[0], grow[1])
        out[k], out[k + 1] = ((s0, e0), a2), ((s1, e1), b2)
    return out


#: a start or goal this close to the geometry is in a narrow place: the demonstration must come near it
TIGHT_END_GAP_M = 0.003
#: how near (m) the demonstrated object must come to such a start or goal
END_REACH_M = 0.005


def _require_reach_of_tight_ends(task, T_ref_path: np.ndarray, clear: ClearanceEstimate) -> None:
    """A task's own start or goal in a narrow place (a nut seated on its stud) must be where the
    demonstration went: a demonstration that never comes near it was recorded with a rigid body's pivot
    off its mesh's origin, or of another motion, and would be learned without its passage."""
    P = np.asarray(T_ref_path)[:, :3, 3]
    for what, T, gap in zip(("start", "goal"), (task.T_ref_start, task.T_ref_goal), clear.end_gaps_m):
        if gap is None or gap > TIGHT_END_GAP_M:
            continue
        d = float(np.min(np.linalg.norm(P - T[:3, 3], axis=1)))
        if d > END_REACH_M:
            raise DemonstrationError(
                f"{task.name}: the demonstration never comes within {d * 1000:.1f} mm of the task's {what}, which "
                f"sits in a narrow place ({gap * 1000:.2f} mm from the geometry): a rigid body's pivot is likely "
                "off its mesh's origin (give [demo] T_body_object), or the recording is of another motion")


def _require_passage(task, ratios: np.ndarray, segments, epsilon: float) -> None:
    """A demonstration that never takes the object through a narrow place has nothing to guide: stop now,
    with the ratios, instead of planning without guidance to the time limit."""
    if not all(_is_free(ratios, s, e, epsilon) for s, e in segments):
        return
    raise LearningError(
        f"{task.name}: no narrow passage in the demonstration: the feasible-sample ratio of every segment is "
        f"above {1.0 - epsilon:.2f} (ratios {float(ratios.min()):.2f}-{float(ratios.max()):.2f} over "
        f"{len(ratios)} poses; a passage shows as ratios well below 1). Check that the demonstration goes "
        "through the passage, and the reference body's pose and the pivots (show_task.py draws the path on the "
        "geometry)")


def learned_clearance_m(task, learned: LearnedConstraints) -> float:
    """The clearance learning measured (files from before it did: measured now along their path)."""
    if learned.clearance_m is not None:
        return learned.clearance_m
    return demo_clearance(task, learned.T_ref_obj).clearance_m


def demo_clearance(task, T_ref_path: np.ndarray) -> ClearanceEstimate:
    """The tightest clearance of ``task``'s scene along a demonstrated path (see :func:`examine_demonstration`)."""
    return examine_demonstration(task, T_ref_path)[0]


def examine_demonstration(task, T_ref_path: np.ndarray, scene=None) -> tuple[ClearanceEstimate, DemoContact]:
    """The tightest clearance of ``task``'s scene along a demonstrated path (and at the task's start and goal
    when known), and how deep the demonstrated poses go into the geometry, in ``scene`` (a checking scene
    of ``task``) or a scene of its own. A decomposition that strays more than a tenth of the clearance is
    warned of."""
    if scene is None:
        client = pb.connect(pb.DIRECT)
        try:
            return examine_demonstration(task, T_ref_path, build_scene(task, client))
        finally:
            pb.disconnect(client)
    est = tightest_clearance(scene, T_ref_path, (task.T_ref_start, task.T_ref_goal))
    contact = demo_contact(scene, T_ref_path, est.clearance_m)
    for rep in task.decomposition:
        if rep.deviation_m > est.clearance_m / 10:
            log.warning("%s: the convex pieces stray %.3f mm from the mesh, more than a tenth of the tightest "
                        "clearance (%.2f mm); give the mesh as convex parts or lower max_deviation_m", rep.source,
                        rep.deviation_m * 1000, est.clearance_m * 1000)
    _warn_if_pivot_is_off(task, T_ref_path)
    log.info("%s: tightest clearance %.3f mm; %.0f %% of the demonstrated poses penetrate the geometry, at most "
             "%.2f mm", task.name, est.clearance_m * 1000, 100 * contact.colliding_share,
             contact.max_penetration_m * 1000)
    return est, contact


def _warn_if_pivot_is_off(task, T_ref_path: np.ndarray) -> None:
    """A warning when the object turns half a turn or more and a point at least 5 mm off its origin (across
    the turning axis) follows a path with a tenth less bend: the rigid body's pivot is likely not at the
    object's origin (:func:`demonstration.steadiest_point`)."""
    p, bend, rot = steadiest_point(T_ref_path)
    if rot < np.pi or bend > 0.9 or np.linalg.norm(p) < 0.005:
        return
    T_body_object = np.eye(4) if task.demo is None else task.demo.T_body_object
    xyz = T_body_object @ np.r_[p, 1.0]
    log.warning("%s: the object turns %.0f deg in the demonstration, and the point %.0f mm from its origin "
                "bends %.0f %% less than the origin does: the rigid body's pivot is likely not at the object's "
                "origin. If so, give the object's origin in the rigid body's frame as [demo] T_body_object, about "
                "{ xyz_m = [%.4f, %.4f, %.4f] }, and check the path in the task's picture", task.name,
                np.degrees(rot), 1000 * np.linalg.norm(p), 100 * (1 - bend), *xyz[:3])


def misplaced_message(task, contact: DemoContact) -> str:
    """What to do when the demonstration and the geometry do not match."""
    return (f"{task.name}: {100 * contact.colliding_share:.0f} % of the demonstrated poses are inside the "
            f"{task.reference.name}'s geometry, up to {contact.max_penetration_m * 1000:.1f} mm deep: the "
            "recording and the meshes do not match. Most often a rigid body's pivot is not at its mesh's "
            "origin: give the mesh's origin in the rigid body's frame as [demo] T_body_object (or "
            "T_body_reference); check the units and the body names too. show_task.py draws the path on the "
            "geometry")
