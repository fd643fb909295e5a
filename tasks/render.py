"""Off-screen rendering (PyBullet ``ER_TINY_RENDERER``: no display, no GPU) and 2D overlays."""
from __future__ import annotations

import cv2
import numpy as np

from pipeline.core.bullet import pb
from tasks.task import Camera

__all__ = ["render", "project", "view_projection", "caption"]


def view_projection(camera: Camera, width: int, height: int, near: float = 0.02, far: float = 8.0):
    view = pb.computeViewMatrix(list(camera.eye), list(camera.target), list(camera.up))
    proj = pb.computeProjectionMatrixFOV(camera.fov_deg, width / height, near, far)
    return view, proj


def render(client: int, camera: Camera, width: int = 960, height: int = 720) -> np.ndarray:
    """RGB image (height, width, 3) uint8 of the scene from ``camera``."""
    view, proj = view_projection(camera, width, height)
    _, _, rgba, _, _ = pb.getCameraImage(width, height, view, proj, renderer=pb.ER_TINY_RENDERER,
                                         lightDirection=[0.4, -0.6, 1.0], lightColor=[1, 1, 1],
                                         lightAmbientCoeff=0.55, lightDiffuseCoeff=0.5, lightSpecularCoeff=0.05,
                                         shadow=0, physicsClientId=client)
    return np.reshape(np.asarray(rgba, dtype=np.uint8), (height, width, 4))[:, :, :3].copy()


def project(points_world: np.ndarray, camera: Camera, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (N, 2) of world points and a mask of those in front of the camera."""
    view, proj = view_projection(camera, width, height)
    V = np.array(view).reshape(4, 4).T  # PyBullet matrices are column-major
    P = np.array(proj).reshape(4, 4).T
    pts = np.c_[np.asarray(points_world, dtype=float), np.ones(len(points_world))]
    clip = (P @ V @ pts.T).T
    w = clip[:, 3]
    ok = w > 1e-6
    ndc = clip[:, :3] / np.where(ok, w, 1.0)[:, None]
    px = np.c_[(ndc[:, 0] + 1) / 2 * width, (1 - ndc[:, 1]) / 2 * height]
    return px, ok


def caption(img: np.ndarray, lines: list, x: int, y: int, scale: float, bottom: bool = False) -> None:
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
