"""Task-space exploration around every demonstrated pose (paper Section 4.2).

Around demonstrated pose i: random rotations (uniform random axis, uniform random spin up to
``rotation_max_rad``) and translations (uniform in a cube sized by the moving object, in the reference
frame); samples outside the pose constraint are drawn again; each is checked against the environment with
PyBullet (object only). Sampling stops at ``n_feasible_max`` feasible or ``n_total_max`` samples. Straight
SE(3) lines, checked so that no point of the object moves more than half the tightest clearance between
checks, join feasible samples into the class reachable from the demonstrated pose (or from the feasible
sample nearest to it when the demonstrated pose itself collides). The feasible-sample ratio of pose i is
|that class| / |all samples of pose i|. Each pose has its own generator seeded by (seed, i), so results do
not depend on the number of worker processes.
"""
from __future__ import annotations

import logging
import math
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import nullcontext
from dataclasses import dataclass, field

import numpy as np

from pipeline.bullet import pb
from mocap_io.transforms import axis_angle_matrices, make_pose, matrix_to_quat
from robots.kinematics import IKConfig
from tasks import build_scene
from tasks.scene import object_radius
from .errors import LearningError
from .processes import helper_context
from .tsr import TSR, tsr_from_dict

__all__ = ["ExplorationConfig", "PoseExploration", "ExplorationResult", "ExplorationScales", "QueryChecker",
           "ExplorationWorkers", "explore", "explore_pose", "exploration_scales"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ExplorationConfig:
    n_total_max: int = 100
    n_feasible_max: int = 40
    rotation_max_rad: float = np.pi / 4  # also limited so the object's rim moves about as far as
    rotation_rim_factor: float = 2.0  # ... this many translation half-widths
    translation_scale: float = 0.25  # cube half-width = scale x the object's radius
    max_neighbors: int = 4  # connection attempts per sample
    n_workers: int = 2  # at most this many processes (this one and n_workers - 1 helpers)
    # helpers start once the jobs left would take this process longer than this (s) at its last job's pace: a
    # spawned helper takes ~0.5-1 s to start (imports, its own scene), more than a cheap exploration (the
    # cup's) lasts; a forked one (pipeline.processes.helper_context) ~0.1 s, and pays on every built-in
    # task (the cup's exploration 0.56 -> 0.47 s, insert_nut's 1.06 -> 0.85 s, hang_tire's 2.65 -> 2.25 s)
    helper_min_work_s: float = 1.5
    fork_helper_min_work_s: float = 0.0  # 0: helpers start with this process's first job
    max_resample: int = 50  # draws per accepted sample before giving up on the pose constraint
    reject_unreachable: bool = False  # drop samples the PR2 cannot hold (IK with the grasp); ~30x a check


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


@dataclass(frozen=True)
class ExplorationResult:
    poses: list = field(default_factory=list)
    ratios: np.ndarray = field(default_factory=lambda: np.zeros(0))
    n_checks: int = 0
    wall_time_s: float = 0.0
    n_processes: int = 1  # processes that explored (this one and the helpers started)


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


def _qmul(a, b):
    """Hamilton product of xyzw quaternions given as 4 floats (scalar code: this runs per line step)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def _line_free(chk: QueryChecker, q0, p0, q1, p1, radius: float, res: float) -> bool:
    """Is the straight SE(3) line from world pose (p0, q0) to (p1, q1) free (xyzw quaternions, metres)?

    Conservative advancement: at parameter s the object is d(s) away from the environment, and no point
    of it moves more than L ds (L = |dp| + angle x radius), so s may advance by max(d, res) / L; ``res``
    (half the tightest clearance) bounds the step where the object is in contact range, so the check
    cannot tunnel through a passage. The distance query's cap starts at 4 res and doubles while the
    object is that clear, up to the rest of the line: a clearance of L (1 - s) proves the rest free. (A query
    costs with its cap; from 4 res, not 20, the wheel's exploration takes 20 % less time for 25 % more
    queries, with the same ratios on every second pose of hang_tire and insert_nut.)"""
    # relative rotation q0^-1 q1 (shortest way) as axis u and angle th
    rx, ry, rz, rw = _qmul((-q0[0], -q0[1], -q0[2], q0[3]), q1)
    if rw < 0.0:
        rx, ry, rz, rw = -rx, -ry, -rz, -rw
    sn = math.sqrt(rx * rx + ry * ry + rz * rz)
    th = 2.0 * math.atan2(sn, rw)
    ux, uy, uz = (rx / sn, ry / sn, rz / sn) if sn > 1e-12 else (0.0, 0.0, 0.0)
    dx, dy, dz = p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]
    L = math.sqrt(dx * dx + dy * dy + dz * dz) + th * radius
    if L <= res:
        return True
    cap = 4.0 * res
    s = res / L  # the start pose is known to be free
    ax, ay, az, aw = q0
    # q0 * (u sin h, cos h) = cos h q0 + sin h (q0 * (u, 0)); the second term once
    bx, by, bz, bw = aw * ux + ay * uz - az * uy, aw * uy - ax * uz + az * ux, aw * uz + ax * uy - ay * ux, \
        -ax * ux - ay * uy - az * uz
    while s < 1.0:
        h = 0.5 * s * th
        sh, ch = math.sin(h), math.cos(h)
        q = (ch * ax + sh * bx, ch * ay + sh * by, ch * az + sh * bz, ch * aw + sh * bw)
        p = [p0[0] + s * dx, p0[1] + s * dy, p0[2] + s * dz]
        rest = L * (1.0 - s)
        c = min(cap, rest)
        d = chk.clearance_pq(p, q, c)
        if d >= rest:
            return True
        if d < -chk.penetration_tol_m:  # the deepest penetration found: the contact check's own test
            return False
        if d >= c:
            cap = 2.0 * cap
        s += max(d, res) / L
    return True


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


def _qmul_left(a: np.ndarray, B: np.ndarray) -> np.ndarray:
    """a (4,) times each of B (n, 4), xyzw, sign fixed so w >= 0: :func:`_qmul` as one matrix product."""
    x, y, z, w = a
    M = np.array([[w, -z, y, x], [z, w, -x, y], [-y, x, w, z], [-x, -y, -z, w]])  # (a * b) = M b
    out = B @ M.T
    out[out[:, 3] < 0] *= -1.0
    return out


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
class _Samples:
    """The samples drawn around one pose: (k, 4, 4) in the reference frame, feasibility (k,), and the
    feasible ones' world positions and xyzw quaternions as PyBullet takes them."""

    samples: np.ndarray
    feasible: np.ndarray
    pw: list
    qw: list


def _draw_samples(chk: QueryChecker, T_world_ref, T_demo, pose_tsr: TSR, cfg: ExplorationConfig,
                  sc: ExplorationScales, rng: np.random.Generator, reachable) -> _Samples:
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
        qs = _qmul_left(q_w_demo, dq).tolist()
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
    return _Samples(samples, np.array(feas, dtype=bool), [p_w_demo.tolist()] + kept_pw,
                    [q_w_demo.tolist()] + kept_qw)


def _connected_class(chk: QueryChecker, Pw: list, Qw: list, demo_ok: bool, cfg: ExplorationConfig,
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
            if any(_line_free(chk, Qw[M], Pw[M], qk, pk, sc.radius_m, sc.res_m) for M in near.tolist()):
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
    sm = _draw_samples(chk, T_world_ref, T_demo, pose_tsr, cfg, sc, rng, reachable)
    demo_ok = not chk(sm.pw[0], sm.qw[0])
    connected = np.zeros(len(sm.samples), dtype=bool)
    fidx = np.flatnonzero(sm.feasible)
    if len(fidx):
        connected[fidx] = _connected_class(chk, sm.pw, sm.qw, demo_ok, cfg, sc)[1:]
    return PoseExploration(samples=sm.samples, feasible=sm.feasible, connected=connected, demo_feasible=demo_ok,
                           n_checks=chk.n)


# ----------------------------------------------------------------------------- worker processes
_W: dict = {}


def _worker_init(task, with_reach: bool = False):
    """Build this process's scene of the task (and, for ``reject_unreachable``, the PR2 in a second
    client, so object checks stay robot-free)."""
    _worker_close()
    client = pb.connect(pb.DIRECT)
    _W["clients"] = [client]
    _W["scene"] = build_scene(task, client, split_object_checks=True)
    _W["task"] = task
    _W["reach"] = None
    if with_reach:
        rclient = pb.connect(pb.DIRECT)
        _W["clients"].append(rclient)
        rscene = build_scene(task, rclient, with_robot=True, attach=False)
        ik_cfg = IKConfig(max_restarts=2)

        def reach(T_ref_obj, rng):
            r = rscene.robot.ik(task.tool_pose_for_object(task.T_world_ref @ T_ref_obj), rng, cfg=ik_cfg)
            return r.success and not rscene.checker.in_collision(r.q)

        _W["reach"] = reach


def _worker_setup(task, with_reach: bool = False):
    """A helper's initializer: what its scene will be; :func:`_worker_ready` builds it (a helper can run
    other work first: the pose constraint, while this process measures the clearance)."""
    _worker_close()
    _W["setup"] = (task, with_reach)


def _worker_ready():
    """Build this helper's scene if it has none yet (also a job of its own: a warm-up)."""
    if "scene" not in _W:
        _worker_init(*_W["setup"])


def _worker_close():
    for c in _W.pop("clients", []):
        try:
            pb.disconnect(c)
        except pb.error:
            pass
    _W.clear()


def _worker_run(args):
    """One job: explore the poses ``idx`` (each with its own generator seeded by (seed, i))."""
    idx, T_demos, pose_tsr_d, cfg, sc, seed = args
    _worker_ready()
    scene, task = _W["scene"], _W["task"]
    pose_tsr = tsr_from_dict(pose_tsr_d)
    out = []
    for i, T in zip(idx, T_demos):
        rng = np.random.default_rng([seed, i])
        reach = None
        if _W.get("reach") is not None:
            ik_rng = np.random.default_rng([seed, i, 1])
            reach = lambda S, f=_W["reach"], g=ik_rng: f(S, g)  # noqa: E731
        out.append((i, explore_pose(scene, task.T_world_ref, T, pose_tsr, cfg, sc, rng, reach)))
    return out


class _JobFeed:
    """Hands out the jobs in order to this process and to the helpers: a helper's next job is submitted from
    its last one's done-callback (in the pool's manager thread), so a helper never waits for this process to
    finish its own job before it gets more work."""

    def __init__(self, jobs: list):
        self.jobs, self.next = jobs, 0
        self.lock = threading.Lock()
        self.futures: list = []
        self.error: BaseException | None = None
        self.submit = None  # ExplorationWorkers.submit, once the helpers run

    def take(self):
        with self.lock:
            if self.next >= len(self.jobs) or self.error is not None:
                return None
            self.next += 1
            return self.jobs[self.next - 1]

    def feed(self, _done=None) -> None:
        """Submit the next job to the pool (also the done-callback of every helper job)."""
        job = self.take()
        if job is None:
            return
        try:
            f = self.submit(_worker_run, job)
        except BaseException as e:  # a broken pool: the main loop reports it
            self.error = e
            return
        self.futures.append(f)
        f.add_done_callback(self.feed)


class ExplorationWorkers:
    """The processes of one task's exploration: this one, with its checking scene (:attr:`scene`), and up to
    ``cfg.n_workers - 1`` helpers, each with its own.

    ``learn`` opens them before it measures the clearance: a forked helper takes the pose constraint
    (:meth:`run`) and builds its scene (:meth:`warm_up`) meanwhile, and the clearance is measured on
    :attr:`scene`, which the exploration then reuses. Spawned helpers (~0.5-1 s to start) wait until the
    exploration shows enough work (``cfg.helper_min_work_s``). :func:`explore` opens its own when not given
    any. A context manager: closing it ends the helpers."""

    def __init__(self, task, cfg: ExplorationConfig = ExplorationConfig()):
        self.task, self.cfg = task, cfg
        self.ctx = helper_context()
        self.n_helpers = max(0, cfg.n_workers - 1)
        forked = self.ctx.get_start_method() == "fork"
        self.min_work_s = cfg.fork_helper_min_work_s if forked else cfg.helper_min_work_s
        self.pool: ProcessPoolExecutor | None = None
        self._submitted = False  # the pool starts its processes on its first job
        self._scene_built = False
        if self.n_helpers and self.min_work_s <= 0:
            self.start_helpers()

    def start_helpers(self) -> None:
        """Make the helpers' pool (its processes start with its first job), if not made yet."""
        if self.pool is None and self.n_helpers:
            self.pool = ProcessPoolExecutor(self.n_helpers, mp_context=self.ctx, initializer=_worker_setup,
                                            initargs=(self.task, self.cfg.reject_unreachable))

    def submit(self, fn, *args) -> Future:
        """``fn(*args)`` in a helper (the pool must be made)."""
        self._submitted = True
        return self.pool.submit(fn, *args)

    def run(self, fn, *args) -> Future:
        """``fn(*args)`` in a helper when there are helpers, else here at once; its Future."""
        if self.pool is not None:
            return self.submit(fn, *args)
        f: Future = Future()
        try:
            f.set_result(fn(*args))
        except Exception as e:  # raised to the caller by f.result(), as from a helper
            f.set_exception(e)
        return f

    def warm_up(self) -> None:
        """The helpers build their scenes now, after the jobs already given to them."""
        if self.pool is not None:
            for _ in range(self.n_helpers):
                self.submit(_worker_ready)

    @property
    def scene(self):
        """This process's checking scene of the task, built on first use (after the helpers are forked,
        so that they do not inherit its PyBullet client)."""
        if not self._scene_built:
            if self.pool is not None and not self._submitted:
                self.warm_up()
            _worker_init(self.task, self.cfg.reject_unreachable)
            self._scene_built = True
        return _W.get("scene")

    @property
    def n_processes(self) -> int:
        return 1 + (0 if self.pool is None else self.n_helpers)

    def close(self) -> None:
        _worker_close()
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> "ExplorationWorkers":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _run_jobs(workers: ExplorationWorkers, jobs: list, on_batch) -> None:
    """Run the jobs in this process and in the helpers of ``workers`` (started now at the latest, see
    below), each helper holding one job at a time and getting the next one as soon as it is done
    (:class:`_JobFeed`). Spawned helpers start once the jobs left, at the pace of this process's last job,
    would take more than ``workers.min_work_s`` (their start-up costs more than it saves on a short
    exploration); this process keeps working while they start. Each pose has its own seed, so who ran it
    does not matter."""
    feed = _JobFeed(jobs)
    done = 0
    seen: set = set()

    def collect(futures):
        nonlocal done
        for f in futures:
            seen.add(f)
            try:
                on_batch(f.result())
            except BrokenProcessPool as e:
                raise LearningError(f"an exploration worker died with {done} of {len(jobs)} jobs done ({e})") from None
            done += 1

    def start_helpers():
        workers.start_helpers()
        feed.submit = workers.submit
        for _ in range(workers.n_helpers):
            feed.feed()

    # the pool's manager thread hands the helper its next job; at Python's default 5 ms switch interval it
    # waits that long for each of its turns at the GIL while this thread explores (~10 ms a job)
    switch = sys.getswitchinterval()
    sys.setswitchinterval(min(switch, 2e-4))
    try:
        if workers.pool is not None:
            start_helpers()
        _ = workers.scene  # this process's, after the helpers' fork
        t_last = time.perf_counter()
        while (job := feed.take()) is not None:
            on_batch(_worker_run(job))
            done += 1
            # the work left at the pace of the last job (jobs differ: free-space poses are cheap, and the
            # hang demonstration reaches its passage only at the end)
            t_now = time.perf_counter()
            last_s, t_last = t_now - t_last, t_now
            if feed.submit is None and workers.n_helpers and last_s * (len(jobs) - feed.next) > workers.min_work_s:
                start_helpers()
            collect([f for f in list(feed.futures) if f.done() and f not in seen])
        while done < len(jobs):
            if feed.error is not None:
                raise LearningError(f"an exploration worker died with {done} of {len(jobs)} jobs done "
                                    f"({feed.error})") from None
            pending = [f for f in list(feed.futures) if f not in seen]
            collect(wait(pending, timeout=0.5, return_when=FIRST_COMPLETED).done)
    finally:
        sys.setswitchinterval(switch)


def explore(task, T_ref_demo: np.ndarray, pose_tsr: TSR, clearance_m: float,
            cfg: ExplorationConfig = ExplorationConfig(), seed: int = 0, progress=None,
            workers: ExplorationWorkers | None = None) -> ExplorationResult:
    """Explore around each demonstrated pose (N, 4, 4) in the reference frame, checking lines at half the
    tightest clearance ``clearance_m``; ``progress(done, total)``. On ``workers`` (opened for ``task`` with
    ``cfg``) when given, else on workers of its own, closed at the end."""
    t0 = time.perf_counter()
    sc = exploration_scales(task, cfg, clearance_m)
    n = len(T_ref_demo)
    chunks = [list(range(k, min(n, k + 5))) for k in range(0, n, 5)]
    jobs = [(c, [T_ref_demo[i] for i in c], pose_tsr.to_dict(), cfg, sc, seed) for c in chunks]
    results: dict[int, PoseExploration] = {}

    def on_batch(batch):
        for i, r in batch:
            results[i] = r
        if progress:
            progress(len(results), n)

    with ExplorationWorkers(task, cfg) if workers is None else nullcontext(workers) as w:
        _run_jobs(w, jobs, on_batch)
        n_proc = w.n_processes
    poses = [results[i] for i in range(n)]
    return ExplorationResult(poses=poses, ratios=np.array([p.ratio for p in poses]),
                             n_checks=sum(p.n_checks for p in poses), wall_time_s=time.perf_counter() - t0,
                             n_processes=n_proc)
