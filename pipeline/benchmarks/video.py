"""What the browser-playable video costs: the same frames encoded as H.264 (the bundled ffmpeg's libx264)
and as OpenCV's MPEG-4 Part 2 (``mp4v``, what the video was before), alternating, in one process; and
the whole execution stage with its video in either codec on the same trajectory (ffmpeg encodes in its
own process, beside the rendering)."""
from __future__ import annotations

import platform
import tempfile
import time
from pathlib import Path

import numpy as np

from pipeline.core.bullet import pb
from tasks import build_scene, get_task
from tasks.render import render
from pipeline.execution import ExecConfig, execute
from pipeline.core.sources import git_commit
from pipeline.execution.video import H264, MP4V, VideoWriter, compose_frame
from pipeline.benchmarks.planning import learned_in, planned_trajectory

__all__ = ["video_benchmark"]


def _frames(task_name: str, n: int, size_wh=(640, 480)) -> list[np.ndarray]:
    """``n`` execution-like frames: the task's scene from its camera, the close-up inset, the captions,
    with the object moved a little from frame to frame (so the encoder has motion to code)."""
    task = get_task(task_name)
    c = pb.connect(pb.DIRECT)
    try:
        scene = build_scene(task, c, with_robot=True, for_rendering=True)
        out = []
        for k in range(n):
            T = task.T_world_start.copy()
            T[:3, 3] += [0.002 * k, 0.0, 0.001 * k]
            scene.set_object_pose(T)
            main = render(c, task.camera, *size_wh)
            inset = render(c, task.close_camera, 256, 192)
            out.append(compose_frame(main, inset, [f"{task_name}  t = {k / 30:5.2f} s", "moving"]))
        return out
    finally:
        pb.disconnect(c)


def execution_with_video(task_name: str, repeats: int = 3) -> dict:
    """Seconds of the execution stage with its video, per codec, alternating (the same trajectory)."""
    task = get_task(task_name)
    traj = planned_trajectory(task, learned_in(task, Path(__file__).resolve().parents[2] / "results" / "learned"))
    out = {H264: [], MP4V: []}
    with tempfile.TemporaryDirectory() as d:
        for r in range(repeats):
            for codec in ((H264, MP4V) if r % 2 == 0 else (MP4V, H264)):
                t0 = time.perf_counter()
                execute(task, traj, ExecConfig(video=True, video_codec=codec), Path(d) / codec)
                out[codec].append(time.perf_counter() - t0)
    return {k: {"best": min(v), "median": float(np.median(v)), "all": v} for k, v in out.items()}


def video_benchmark(task_name: str = "hang_tire", n_frames: int = 180, repeats: int = 5,
                    execution_repeats: int = 3) -> dict:
    frames = _frames(task_name, n_frames)
    times = {H264: [], MP4V: []}
    sizes = {}
    with tempfile.TemporaryDirectory() as d:
        for r in range(repeats):
            for codec in ((H264, MP4V) if r % 2 == 0 else (MP4V, H264)):
                t0 = time.perf_counter()
                w = VideoWriter(Path(d) / f"{codec}.mp4", 30.0, frames[0].shape[1::-1], codec=codec)
                for f in frames:
                    w.write(f)
                p = w.close()
                times[codec].append(time.perf_counter() - t0)
                sizes[codec] = p.stat().st_size
    return {"task": task_name, "frames": n_frames, "size_wh": list(frames[0].shape[1::-1]), "repeats": repeats,
            "encode_s": {k: {"best": min(v), "median": float(np.median(v)), "all": v} for k, v in times.items()},
            "file_bytes": sizes, "h264_over_mp4v_median": float(np.median(times[H264]) / np.median(times[MP4V])),
            "execution_with_video_s": (ex := execution_with_video(task_name, execution_repeats)),
            "execution_h264_over_mp4v_median": ex[H264]["median"] / ex[MP4V]["median"],
            "commit": git_commit(), "machine": f"{platform.node()} {platform.machine()}"}
