"""Headless video of an execution: frames from PyBullet's ``ER_TINY_RENDERER`` (no display, no GPU), a
close-up inset at the passage, overlays (demonstrated path as a ghost line, stage and time), and a
keyframe montage like the paper's Fig. 7.

Codec: H.264 (``libx264``, ``yuv420p``, ``+faststart``), which every browser plays, encoded by the ffmpeg
binary that the ``imageio-ffmpeg`` wheel bundles. Where that encoder is missing, the writer falls back to
OpenCV's MPEG-4 Part 2 (``mp4v``, plays in VLC and mpv, not in browsers) and says so in ``codec``.
"""
from __future__ import annotations

import logging
import os
import subprocess
import tempfile
from functools import lru_cache
from pathlib import Path

import cv2
import imageio_ffmpeg
import numpy as np

from mocap_io.atomic import umask_mode
from pipeline.core.errors import ExecutionError
from tasks.render import caption

__all__ = ["H264", "MP4V", "VideoWriter", "h264_available", "compose_frame", "montage", "read_video"]

log = logging.getLogger(__name__)
H264 = "h264"
MP4V = "mp4v"


@lru_cache(maxsize=1)
def h264_available() -> bool:
    """Does the bundled ffmpeg have the libx264 encoder?"""
    try:
        r = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-hide_banner", "-encoders"], capture_output=True,
                           text=True, timeout=30)
    except (OSError, RuntimeError, subprocess.SubprocessError):
        return False
    return any(line.split()[1:2] == ["libx264"] for line in r.stdout.splitlines() if line.strip())


class VideoWriter:
    """Frames (H, W, 3) RGB uint8 appended to a temporary file, renamed to ``path`` by :meth:`close`
    (atomic: an interrupted run leaves no half-written video). ``codec`` is :data:`H264` or, where the
    bundled ffmpeg has no libx264 (or ``codec=MP4V`` is asked for), :data:`MP4V`."""

    def __init__(self, path, fps: float, size_wh: tuple[int, int], codec: str | None = None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.stem}.", suffix=self.path.suffix, dir=self.path.parent)
        os.close(fd)
        self._tmp = Path(tmp)
        self.size = tuple(size_wh)
        self.codec = codec or (H264 if h264_available() else MP4V)
        if self.codec == MP4V and codec is None:
            log.warning("the bundled ffmpeg has no libx264: %s is MPEG-4 Part 2, which browsers do not play",
                        self.path.name)
        self.n_frames = 0
        self._gen = self._cv = None
        if self.codec == H264:
            self._gen = imageio_ffmpeg.write_frames(
                str(self._tmp), self.size, fps=float(fps), codec="libx264", pix_fmt_in="rgb24",
                pix_fmt_out="yuv420p", macro_block_size=2, quality=None, ffmpeg_log_level="error",
                output_params=["-preset", "veryfast", "-crf", "23", "-movflags", "+faststart"])
            self._gen.send(None)
        else:
            self._cv = cv2.VideoWriter(str(self._tmp), cv2.VideoWriter_fourcc(*MP4V), float(fps), self.size)
            if not self._cv.isOpened():
                self._tmp.unlink(missing_ok=True)
                raise ExecutionError(f"{self.path}: OpenCV cannot open an {MP4V} video writer")

    def write(self, rgb: np.ndarray) -> None:
        if rgb.shape[1::-1] != self.size:
            raise ValueError(f"frame of {rgb.shape[1]}x{rgb.shape[0]} for a {self.size[0]}x{self.size[1]} video")
        if self._gen is not None:
            self._gen.send(np.ascontiguousarray(rgb, dtype=np.uint8))
        else:
            self._cv.write(cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR))
        self.n_frames += 1

    def _release(self) -> None:
        if self._gen is not None:
            self._gen.close()  # ffmpeg finishes the file (and moves the index to the front: +faststart)
            self._gen = None
        if self._cv is not None:
            self._cv.release()
            self._cv = None

    def close(self) -> Path:
        self._release()
        os.chmod(self._tmp, umask_mode())  # mkstemp made it 0600; the other artefacts follow the umask
        os.replace(self._tmp, self.path)
        return self.path

    def abort(self) -> None:
        try:
            self._release()
        finally:
            self._tmp.unlink(missing_ok=True)


def compose_frame(main: np.ndarray, inset: np.ndarray | None, text_lines=(), ghost_px: np.ndarray | None = None) -> np.ndarray:
    """The main view with the close-up inset (top right, framed), a ghost polyline (pixel coordinates) and
    text lines (top left)."""
    img = main.copy()
    if ghost_px is not None and len(ghost_px) > 1:
        pts = np.round(ghost_px).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(img, [pts], False, (255, 170, 0), 2, cv2.LINE_AA)
    if inset is not None:
        h, w = inset.shape[:2]
        H, W = img.shape[:2]
        y0, x0 = 8, W - w - 8
        img[y0:y0 + h, x0:x0 + w] = inset
        caption(img[y0:y0 + h, x0:x0 + w], ["close-up"], 4, 4, 0.45, bottom=True)
        cv2.rectangle(img, (x0 - 1, y0 - 1), (x0 + w, y0 + h), (30, 30, 30), 2)
    caption(img, list(text_lines), 8, 8, 0.6)
    return img


def montage(frames: list[np.ndarray], cols: int = 3) -> np.ndarray:
    """Frames in a grid (the paper's Fig. 7 keyframes); each frame carries its own caption."""
    h, w = frames[0].shape[:2]
    rows = int(np.ceil(len(frames) / cols))
    out = np.full((rows * h, cols * w, 3), 255, np.uint8)
    for k, f in enumerate(frames):
        r, c = divmod(k, cols)
        out[r * h:(r + 1) * h, c * w:(c + 1) * w] = f
    return out


def read_video(path) -> list[np.ndarray]:
    """Decode a video back into RGB frames (for tests and checks)."""
    cap = cv2.VideoCapture(str(path))
    out = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        out.append(cv2.cvtColor(f, cv2.COLOR_BGR2RGB))
    cap.release()
    return out
