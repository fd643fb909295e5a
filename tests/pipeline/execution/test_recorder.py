"""The execution video rendered in two processes: the helper's frames are the frames this process would
render, in order, and the video and keyframes are written."""
import os
import signal
import time
from dataclasses import dataclass

import numpy as np
import pybullet as pb
import pytest

from pipeline.execution.recorder import ExecutionRecorder, Snapshot, render_snapshots
from pipeline.execution.video import read_video
from tasks import build_scene, get_task


@dataclass(frozen=True)
class _Cfg:
    physics_hz: float = 240.0
    fps: float = 240.0  # every step is a video frame
    size_wh: tuple = (160, 120)
    inset_wh: tuple = (64, 48)
    n_keyframes: int = 3
    video_codec: str | None = None


def _snaps(scene, n):
    robot = scene.robot
    q0 = robot.get_arm()
    out = []
    for k in range(n):
        q = q0 + 0.15 * k  # the arm turns a little further in each frame
        T = robot.fk(q) @ scene.task.T_tool_object
        joints = np.r_[q, robot.gripper_values(scene.task.gripper_opening_m)]
        out.append(Snapshot(k / 240.0, "moving", joints, T))
    return out


@pytest.fixture(scope="module")
def nut_scene():
    task = get_task("remove_nut")
    c = pb.connect(pb.DIRECT)
    yield build_scene(task, c, with_robot=True, for_rendering=True, contact_breaking_threshold_m=None,
                      freeze_held=True)
    pb.disconnect(c)


def _here(scene, snaps):
    """The frames this process renders for ``snaps``."""
    return render_snapshots(scene, scene.task, snaps, _Cfg.size_wh, _Cfg.inset_wh, None)


def _same(a, b) -> bool:
    return len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))


def test_the_helper_renders_the_frames_this_process_would(tmp_path, nut_scene):
    scene, task = nut_scene, nut_scene.task
    snaps = _snaps(scene, 6)
    here = _here(scene, snaps)
    assert not np.array_equal(here[0], here[-1])  # the frames differ: the arm moved
    rec = ExecutionRecorder(task, _Cfg(), tmp_path, None, helper=True)
    rec.snaps = snaps
    both = rec._render(scene, None)
    rec.close()
    assert _same(here, both)
    rec2 = ExecutionRecorder(task, _Cfg(), tmp_path, None, helper=True)
    rec2.snaps = rec.snaps
    video, keys = rec2.finish(scene)
    assert rec2.n_frames == 6 and keys is not None and keys.is_file()
    assert len(read_video(video)) == 6


def test_frames_sent_to_the_helper_while_recording_come_back_in_order(tmp_path, nut_scene):
    """Batches go to the helper as the snapshots come; at the end those it has not begun come back and the
    rest is split: the frames are still those this process would render, in order, however the work fell."""
    snaps = _snaps(nut_scene, 11)
    rec = ExecutionRecorder(nut_scene.task, _Cfg(), tmp_path, None, helper=True, batch=2)
    rec._ready.result()
    for s in snaps:
        rec.add(s)
        if len(rec.sent) == 1:
            rec.sent[0][2].result()  # the first batch is done before the others are sent
    assert len(rec.sent) == 5
    seen = []
    frames = rec._render(nut_scene, lambda k, n: seen.append((k, n)))
    rec.close()
    assert _same(_here(nut_scene, snaps), frames)
    assert seen[-1] == (11, 11) and all(k <= n for k, n in seen)


def test_a_helper_killed_while_recording_leaves_every_frame_in_order(tmp_path, nut_scene):
    """The helper dies (SIGKILL) after its first batch: sending to it fails from then on, and every frame is
    rendered here, those this process would render, in order."""
    snaps = _snaps(nut_scene, 7)
    rec = ExecutionRecorder(nut_scene.task, _Cfg(), tmp_path, None, helper=True, batch=2)
    rec._ready.result()
    for k, s in enumerate(snaps):
        rec.add(s)
        if k == 2:
            rec.sent[0][2].result()
            for pid in list(rec.pool._processes):
                os.kill(pid, signal.SIGKILL)
            t_end = time.monotonic() + 20
            while not rec.pool._broken and time.monotonic() < t_end:  # until the pool knows
                time.sleep(0.01)
    frames = rec._render(nut_scene, None)
    rec.close()
    assert _same(_here(nut_scene, snaps), frames)
