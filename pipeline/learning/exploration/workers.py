"""The processes of one task's exploration: this one and up to ``n_workers - 1`` helpers (started by
:func:`pipeline.core.processes.helper_context`), each with its own PyBullet scene, sharing the jobs so that
a helper gets its next job as soon as it finishes one. Each pose has its own generator seeded by (seed, i),
so results do not depend on the number of processes or on who ran which job."""
from __future__ import annotations

import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool

import numpy as np

from pipeline.core.bullet import pb
from pipeline.core.errors import LearningError
from pipeline.core.processes import helper_context
from pipeline.core.tsr import tsr_from_dict
from pipeline.learning.exploration.connectivity import explore_pose
from pipeline.learning.exploration.sampling import ExplorationConfig
from robots.kinematics import IKConfig
from tasks import build_scene

__all__ = ["ExplorationWorkers", "run_jobs"]

#: this process's exploration state: its PyBullet clients, scene and task (a helper's, or this process's own)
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


def run_jobs(workers: ExplorationWorkers, jobs: list, on_batch) -> None:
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
