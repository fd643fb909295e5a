"""The video writer (:mod:`pipeline.execution.video`): H.264 a browser plays, written atomically."""
import numpy as np
import pybullet as pb
import pytest


def test_video_writer_round_trip(tmp_path):
    import imageio_ffmpeg

    from pipeline.execution.video import H264, VideoWriter, compose_frame, h264_available, read_video
    from tasks import build_scene, get_task
    from tasks.render import render

    task = get_task("remove_nut")
    c = pb.connect(pb.DIRECT)
    try:
        build_scene(task, c, with_robot=True, for_rendering=True)
        main = render(c, task.camera, 160, 120)
        inset = render(c, task.close_camera, 64, 48)
    finally:
        pb.disconnect(c)
    w = VideoWriter(tmp_path / "v.mp4", 10, (160, 120))
    assert w.codec == H264 or not h264_available()
    for k in range(12):
        w.write(compose_frame(main, inset, [f"frame {k}"]))
    path = w.close()
    if w.codec == H264:  # what browsers play: H.264 in yuv420p, the index ahead of the data (+faststart)
        meta = next(imageio_ffmpeg.read_frames(str(path)))
        assert meta["codec"].startswith("h264") and "yuv420p" in meta["pix_fmt"], meta
        data = path.read_bytes()
        assert data.find(b"moov") < data.find(b"mdat")
    frames = read_video(path)
    assert len(frames) == 12
    assert all(f.shape == (120, 160, 3) for f in frames)
    assert frames[5].std() > 15  # not blank
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4"]  # the temporary file was renamed
    from mocap_io.atomic import umask_mode

    assert (path.stat().st_mode & 0o777) == umask_mode()  # like every other artefact, not mkstemp's 0600
    with pytest.raises(ValueError, match="frame of"):
        VideoWriter(tmp_path / "w.mp4", 10, (160, 120)).write(np.zeros((10, 10, 3), np.uint8))
