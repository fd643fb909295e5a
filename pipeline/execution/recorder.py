"""The execution's video and keyframes, rendered in two processes.

While the physics runs, each step the video needs (one every ``physics_hz / fps`` steps) is recorded as a
snapshot: the robot's movable joints and the object's pose, a few hundred bytes.
Rendering (PyBullet's CPU ``ER_TINY_RENDERER``, ~0.1 s for a 640x480 frame and its inset) is the larger
cost, so it does not run inside the physics loop. A helper process, started with the recorder (forked where
:func:`pipeline.core.processes.helper_context` allows, so it is ready within about a second), builds the same
scene and renders batches of snapshots as the physics records them, on the machine's other core. At the
end, the batches it has not begun come back, and what is left is split so that both processes finish
together. The frames are then written in order. Without a helper (it failed to start), this process
renders every frame.
"""
from __future__ import annotations

import logging
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from mocap_io.atomic import atomic_write_bytes
from mocap_io.transforms import pose_from_pq, pq_from_pose
from pipeline.core.bullet import pb
from tasks import build_scene
from tasks.render import project, render
from pipeline.core.processes import helper_context
from pipeline.execution.video import VideoWriter, compose_frame, montage

__all__ = ["Snapshot", "ExecutionRecorder", "render_snapshots"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Snapshot:
    """The state a frame shows: the time, the phase's name, the robot's movable joints (arm, then gripper)
    and ``T_world_object``."""

    t: float
    phase: str
    joints: np.ndarray
    T_world_object: np.ndarray


def render_snapshots(scene, task, snaps: list[Snapshot], size_wh: tuple, inset_wh: tuple,
                     ghost_px: np.ndarray | None, on_frame=None) -> list[np.ndarray]:
    """The composed frames (main view, close-up inset, ghost line, caption) of ``snaps`` in ``scene``;
    ``on_frame(n_done)`` after each."""
    robot, c = scene.robot, scene.robot.client
    idx = list(robot.arm_joints) + list(robot.gripper_joints)
    out = []
    for s in snaps:
        pb.resetJointStatesMultiDof(robot.body, idx, [[float(v)] for v in s.joints], physicsClientId=c)
        p, q = pq_from_pose(s.T_world_object)
        pb.resetBasePositionAndOrientation(scene.moving, p.tolist(), q.tolist(), physicsClientId=c)
        main = render(c, task.camera, *size_wh)
        inset = render(c, task.close_camera, *inset_wh)
        out.append(compose_frame(main, inset, [f"{task.name}  t = {s.t:5.2f} s", s.phase], ghost_px))
        if on_frame is not None:
            on_frame(len(out))
    return out


_HELPER: dict = {}


def _helper_init(task) -> None:
    c = pb.connect(pb.DIRECT)
    _HELPER["scene"] = build_scene(task, c, with_robot=True, for_rendering=True, freeze_held=True)
    _HELPER["task"] = task


def _helper_ready() -> bool:
    return "scene" in _HELPER


def _helper_render(snaps, size_wh, inset_wh, ghost_px) -> list[np.ndarray]:
    return render_snapshots(_HELPER["scene"], _HELPER["task"], snaps, size_wh, inset_wh, ghost_px)


class ExecutionRecorder:
    """Snapshots every ``frame_every`` physics steps, sent to the helper in batches of ``batch`` as they
    come; :meth:`finish` renders the rest (this process and the helper) into ``out_dir/execution.mp4`` and,
    from ``n_keyframes`` frames spread over the run, first and last included, ``out_dir/keyframes.png``,
    with the demonstrated path ``ghost_world`` (n, 3) drawn as a ghost line."""

    def __init__(self, task, cfg, out_dir: Path, ghost_world, helper: bool = True, batch: int = 4):
        self.task, self.cfg, self.out_dir = task, cfg, Path(out_dir)
        self.frame_every = max(1, int(round(cfg.physics_hz / cfg.fps)))
        self.batch = max(1, int(batch))
        self.snaps: list[Snapshot] = []
        self.sent: list[tuple[int, int, object]] = []  # (first, end, future) of each batch given to the helper
        self.n_sent = 0
        self.n_frames = 0
        self.codec = None
        self.ghost_px = None
        if ghost_world is not None:
            px, ok = project(np.asarray(ghost_world), task.camera, *cfg.size_wh)
            self.ghost_px = px[ok]
        self.pool = None
        if helper:
            try:
                self.pool = ProcessPoolExecutor(1, mp_context=helper_context(), initializer=_helper_init,
                                                initargs=(task,))
                self._ready = self.pool.submit(_helper_ready)  # starts the helper now, while the physics runs
            except OSError as e:  # no process to spare: render here
                log.info("no helper process for rendering (%s): rendering in this process", e)
                self.pool = None

    def step(self, scene, k: int, t: float, phase) -> None:
        if k % self.frame_every:
            return
        robot, c = scene.robot, scene.robot.client
        idx = list(robot.arm_joints) + list(robot.gripper_joints)
        q = np.array([s[0] for s in pb.getJointStates(robot.body, idx, physicsClientId=c)])
        p, o = pb.getBasePositionAndOrientation(scene.moving, physicsClientId=c)
        self.add(Snapshot(t, str(phase), q, pose_from_pq(p, o)))

    def add(self, snap: Snapshot) -> None:
        """Keep ``snap`` for the video; a full batch of unsent snapshots goes to the helper."""
        self.snaps.append(snap)
        if self.pool is not None and len(self.snaps) - self.n_sent >= self.batch:
            self._send(self.n_sent, len(self.snaps))

    def _send(self, a: int, b: int) -> None:
        fut = self._submit(a, b)
        if fut is not None:
            self.sent.append((a, b, fut))
            self.n_sent = b

    def _submit(self, a: int, b: int):
        """The helper's future for snapshots a:b, or None when the helper is gone (then this process renders
        every frame)."""
        try:
            return self.pool.submit(_helper_render, self.snaps[a:b], self.cfg.size_wh, self.cfg.inset_wh,
                                    self.ghost_px)
        except (BrokenProcessPool, RuntimeError) as e:
            log.warning("the rendering helper is gone (%s): rendering in this process", e)
            self.close()
            return None

    def _render(self, scene, progress) -> list[np.ndarray]:
        size, inset = self.cfg.size_wh, self.cfg.inset_wh
        snaps, n = self.snaps, len(self.snaps)
        if self.pool is None:
            return render_snapshots(scene, self.task, snaps, size, inset, self.ghost_px,
                                    None if progress is None else (lambda k: progress(k, n)))
        # the batches the helper has not begun come back; it keeps those it is rendering
        kept = []
        for a, b, f in self.sent:
            if not f.cancel():
                kept.append((a, b, f))
        start = kept[-1][1] if kept else 0
        busy = sum(b - a for a, b, f in kept if not f.done())
        # this process takes the tail, the helper the rest after its batches in hand: both end together
        mine = min(n - start, (n - start + busy + 1) // 2)
        split = n - mine
        if split > start:
            fut = self._submit(start, split)
            if fut is None:  # the helper is gone: its share is rendered here
                return self._render(scene, progress)
            kept.append((start, split, fut))

        log.debug("rendering: %d of %d frames done or in hand by the helper, %d more for it, %d here",
                  start, n, split - start, mine)

        def count(k: int) -> None:  # the frames the helper has finished and the ones rendered here
            if progress is not None:
                progress(min(n, sum(b - a for a, b, f in kept if f.done()) + k), n)

        tail = render_snapshots(scene, self.task, snaps[split:], size, inset, self.ghost_px, count)
        frames = []
        for a, b, f in kept:
            try:
                frames += f.result()
            except Exception as e:  # the helper died: render its part here
                log.warning("the rendering helper failed (%s): rendering its frames in this process", e)
                frames += render_snapshots(scene, self.task, snaps[a:b], size, inset, self.ghost_px)
        if progress is not None:
            progress(n, n)
        return frames + tail

    def finish(self, scene, progress=None) -> tuple[Path | None, Path | None]:
        """Render, write the video and the keyframe montage; returns (video, keyframes) paths.
        ``progress(done, total)`` counts the frames rendered."""
        try:
            frames = self._render(scene, progress)
        finally:
            self.close()
        writer = VideoWriter(self.out_dir / "execution.mp4", self.cfg.physics_hz / self.frame_every, self.cfg.size_wh,
                             codec=self.cfg.video_codec)
        try:
            for f in frames:
                writer.write(f)
        except BaseException:
            writer.abort()
            raise
        self.n_frames, self.codec = writer.n_frames, writer.codec
        video = writer.close()
        keys = None
        keys_at = np.unique(np.linspace(0, len(frames) - 1, self.cfg.n_keyframes).round().astype(int)) if frames else []
        keyframes = [frames[i] for i in keys_at]
        if keyframes:
            ok, buf = cv2.imencode(".png", cv2.cvtColor(montage(keyframes, 3), cv2.COLOR_RGB2BGR))
            if ok:
                keys = atomic_write_bytes(self.out_dir / "keyframes.png", buf.tobytes())
        return video, keys

    def close(self) -> None:
        """Stop the helper (also on an error in the run)."""
        if self.pool is not None:
            self.pool.shutdown(wait=False, cancel_futures=True)
            self.pool = None
