"""Headless video of an execution: frames from PyBullet's ``ER_TINY_RENDERER`` (no display, no GPU), a
close-up inset at the passage, overlays (demonstrated path as a ghost line, stage and time), encoded with
opencv-python-headless, and a keyframe montage like the paper's Fig. 7.

Codec: the PyPI opencv-python-headless wheels carry no H.264 encoder, so ``execution.mp4`` is MPEG-4
Part 2 (fourcc ``mp4v``): it plays in VLC, mpv and most desktop players, not in every browser.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import cv2
import numpy as np

from mocap_io.atomic import umask_mode
from .errors import ExecutionError

__all__ = ["FOURCC", "VideoWriter", "compose_frame", "montage", "read_video"]

FOURCC = "mp4v"


class VideoWriter:
    """Frames (H, W, 3) RGB uint8 appended to a temporary file, renamed to ``path`` by :meth:`close`
    (atomic: an interrupted run leaves no half-written video)."""

    def __init__(self, path, fps: float, size_wh: tuple[int, int]):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.stem}.", suffix=self.path.suffix, dir=self.path.parent)
        os.close(fd)
        self._tmp = Path(tmp)
        self.size = tuple(size_wh)
        self._w = cv2.VideoWriter(str(self._tmp), cv2.VideoWriter_fourcc(*FOURCC), float(fps), self.size)
        if not self._w.isOpened():
            self._tmp.unlink(missing_ok=True)
            raise ExecutionError(f"{self.path}: OpenCV cannot open a {FOURCC} video writer")
        self.n_frames = 0

    def write(self, rgb: np.ndarray) -> None:
        if rgb.shape[1::-1] != self.size:
            raise ValueError(f"frame of {rgb.shape[1]}x{rgb.shape[0]} for a {self.size[0]}x{self.size[1]} video")
        self._w.write(cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2BGR))
        self.n_frames += 1

    def close(self) -> Path:
        self._w.release()
        os.chmod(self._tmp, umask_mode())  # mkstemp made it 0600; the other artefacts follow the umask
        os.replace(self._tmp, self.path)
        return self.path

    def abort(self) -> None:
        self._w.release()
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
        _caption(img[y0:y0 + h, x0:x0 + w], ["close-up"], 4, 4, 0.45, bottom=True)
        cv2.rectangle(img, (x0 - 1, y0 - 1), (x0 + w, y0 + h), (30, 30, 30), 2)
    _caption(img, list(text_lines), 8, 8, 0.6)
    return img


def _caption(img: np.ndarray, lines: list, x: int, y: int, scale: float, bottom: bool = False) -> None:
    """White text lines on a translucent dark box, its top-left corner at (x, y) (bottom-left with
    ``bottom``): readable on the light floor and on the dark robot alike."""
    if not lines:
        return
    font, pad = cv2.FONT_HERSHEY_SIMPLEX, 5
    sizes = [cv2.getTextSize(line, font, scale, 1) for line in lines]
    lh = max(h + b for (_, h), b in sizes) + 4
    w = max(tw for (tw, _), _ in sizes) + 2 * pad
    h = lh * len(lines) + 2 * pad - 4
    if bottom:
        y = img.shape[0] - y - h
    y0, y1, x1 = max(0, y), min(img.shape[0], y + h), min(img.shape[1], x + w)
    box = img[y0:y1, x:x1].astype(np.float32)
    img[y0:y1, x:x1] = (0.35 * box + 0.65 * 20).astype(np.uint8)
    for k, (line, ((_, th), _)) in enumerate(zip(lines, sizes)):
        cv2.putText(img, line, (x + pad, y + pad + th + k * lh), font, scale, (255, 255, 255), 1, cv2.LINE_AA)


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
