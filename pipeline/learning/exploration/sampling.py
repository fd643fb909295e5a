"""Drawing the samples around one demonstrated pose (paper Section 4.2), and the object-only checker that
answers their PyBullet queries.

Around demonstrated pose i: random rotations (uniform random axis, uniform random spin up to
``rotation_max_rad``) and translations (uniform in a cube sized by the moving object, in the reference
frame); samples outside the pose constraint are drawn again; each is checked against the environment with
PyBullet (object only). Sampling stops at ``n_feasible_max`` feasible or ``n_total_max`` samples.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mocap_io.transforms import axis_angle_matrices, make_pose, matrix_to_quat, quat_premultiply
from pipeline.core.tsr import TSR
from tasks.scene import object_radius

__all__ = ["ExplorationConfig", "ExplorationScales", "QueryChecker", "exploration_scales", "draw_samples", "Samples"]


@dataclass(frozen=True)
class ExplorationConfig:
    """The exploration around each demonstrated pose (paper Section 4.2)."""

    n_total_max: int = 100  # samples per demonstrated pose, at most
    n_feasible_max: int = 40  # ... or until this many are feasible
    rotation_max_rad: float = np.pi / 4  # also limited so the object's rim moves about as far as
    rotation_rim_factor: float = 2.0  # ... this many translation half-widths
    translation_scale: float = 0.25  # cube half-width = scale x the object's radius
    max_neighbors: int = 4  # connection attempts per sample
    n_workers: int = 2  # at most this many processes (this one and n_workers - 1 helpers)
    # spawned helpers start once the jobs left would take this process longer than this (s) at its last job's
    # pace (docs/defaults.md)
    helper_min_work_s: float = 1.5
    fork_helper_min_work_s: float = 0.0  # the same for forked helpers (s); 0: they start with the first job
    max_resample: int = 50  # draws per accepted sample before giving up on the pose constraint
    reject_unreachable: bool = False  # drop samples the PR2 cannot hold (IK with the grasp); ~30x a check



class QueryChecker:
    """Object-only checks of world poses (``chk(p, q) -> in collision``, ``chk.clearance_pq(p, q, cap)``),
    counted in ``n``. Pass a subclass to :func:`explore_pose` to record or time the queries."""

    def __init__(self, scene):
        self.n = 0
        self.penetration_tol_m = scene.penetration_tol_m  # deeper than this is a collision
        self._coll = scene.object_in_collision_pq
        self._clear = scene.object_clearance_pq

    def __call__(self, p, q) -> bool:
        self.n += 1
        return self._coll(p, q)

    def clearance_pq(self, p, q, cap: float) -> float:
        self.n += 1
        return self._clear(p, q, cap)


def _draw_axis_angles(rng: np.random.Generator, n: int, max_angle: float) -> tuple[np.ndarray, np.ndarray]:
    """n small rotations: uniform random axis (n, 3), uniform spin in [0, max_angle] (n,)."""
    u = rng.normal(size=(n, 3))
    u /= np.sqrt(np.einsum("ij,ij->i", u, u))[:, None]
    return u, rng.uniform(0.0, max_angle, n)


def _rotations(u: np.ndarray, ang: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotations by ang (n,) about unit axes u (n, 3) as matrices (n, 3, 3) and xyzw quaternions (n, 4)."""
    n = len(ang)
    R = axis_angle_matrices(u, ang)
    q = np.empty((n, 4))
    q[:, :3] = np.sin(0.5 * ang)[:, None] * u
    q[:, 3] = np.cos(0.5 * ang)
    return R, q


@dataclass(frozen=True)
class ExplorationScales:
    """Lengths of one task's exploration (m): the object's radius, the half-width of the translation cube,
    and the line-check resolution (half the tightest clearance)."""

    radius_m: float
    half_m: float
    res_m: float


def exploration_scales(task, cfg: ExplorationConfig, clearance_m: float) -> ExplorationScales:
    """The scales of ``task``'s exploration with the tightest clearance ``clearance_m``
    (:func:`tasks.clearance.tightest_clearance`)."""
    radius = object_radius(task)
    return ExplorationScales(radius, cfg.translation_scale * radius, clearance_m / 2)


@dataclass
class Samples:
    """The samples drawn around one pose: (k, 4, 4) in the reference frame, feasibility (k,), and the
    feasible ones' world positions and xyzw quaternions as PyBullet takes them."""

    samples: np.ndarray
    feasible: np.ndarray
    pw: list
    qw: list


def draw_samples(chk: QueryChecker, T_world_ref, T_demo, pose_tsr: TSR, cfg: ExplorationConfig,
                  sc: ExplorationScales, rng: np.random.Generator, reachable) -> Samples:
    """Samples around ``T_demo`` inside the pose constraint until ``n_feasible_max`` feasible or
    ``n_total_max`` in all. Candidates are drawn in batches sized by the pose constraint's acceptance rate
    and the feasible rate so far (the cup's upright box accepts ~8 % of them), so that sampling costs a
    few numpy calls per pose and few candidates beyond those used."""
    max_angle = min(cfg.rotation_max_rad, cfg.rotation_rim_factor * sc.half_m / sc.radius_m)
    Rw_demo = T_world_ref[:3, :3] @ T_demo[:3, :3]
    q_w_demo = matrix_to_quat(Rw_demo)
    p_w_demo = T_world_ref[:3, :3] @ T_demo[:3, 3] + T_world_ref[:3, 3]
    kept_R, kept_P, kept_pw, kept_qw, feas = [], [], [], [], []
    n_feas = draws = accepted = 0
    limit = cfg.max_resample * cfg.n_total_max
    while len(feas) < cfg.n_total_max and n_feas < cfg.n_feasible_max and draws <= limit:
        # samples still needed: to the total cap, or to the feasible cap at the feasible rate seen so far
        f_rate = (n_feas + 1.0) / (len(feas) + 1.0)
        need = min(cfg.n_total_max - len(feas), (cfg.n_feasible_max - n_feas) / max(f_rate, 0.05))
        rate = (accepted + 1.0) / (draws + 1.0)
        batch = int(min(max(1.2 * need / rate + 4, 16), 4096, limit + 1 - draws))
        u, ang = _draw_axis_angles(rng, batch, max_angle)
        draws += batch
        ok = pose_tsr.contains_axis_angle(u, ang, 1e-9, left=Rw_demo)
        dR, dq = _rotations(u[ok], ang[ok])  # matrices only for the candidates the constraint kept
        n_ok = len(dR)
        accepted += n_ok
        if not n_ok:
            continue
        R = T_demo[:3, :3] @ dR
        # translations (independent of the rotation) only for the candidates the constraint kept
        dP = rng.uniform(-sc.half_m, sc.half_m, (n_ok, 3))
        P = T_demo[:3, 3] + dP
        ps = (p_w_demo + dP @ T_world_ref[:3, :3].T).tolist()
        qs = quat_premultiply(q_w_demo, dq, matmul=True).tolist()
        used = []
        for k, p, q in zip(range(n_ok), ps, qs):
            if reachable is not None and not reachable(make_pose(R[k], P[k])):
                continue  # dropped like a pose-constraint rejection (IK only for candidates used)
            f = not chk(p, q)
            used.append(k)
            feas.append(f)
            if f:
                n_feas += 1
                kept_pw.append(p)
                kept_qw.append(q)
                if n_feas >= cfg.n_feasible_max:
                    break
            if len(feas) >= cfg.n_total_max:
                break
        kept_R.append(R[used])
        kept_P.append(P[used])
    samples = np.repeat(np.eye(4)[None], len(feas), axis=0)
    if feas:
        samples[:, :3, :3], samples[:, :3, 3] = np.concatenate(kept_R), np.concatenate(kept_P)
    return Samples(samples, np.array(feas, dtype=bool), [p_w_demo.tolist()] + kept_pw,
                    [q_w_demo.tolist()] + kept_qw)
