"""How the synthetic demonstration's hand and capture differ from its script: 8-12 Hz hand tremor, slow drift,
a few slight-collision episodes (as real demonstrations have, paper Section 4.2), sway, then the capture
(the lab's Y-up mocap world placed arbitrarily, marker noise and occlusion gaps)."""
from __future__ import annotations


import numpy as np

from mocap_io import RigidBodyTrack, Take, TakeMetadata
from mocap_io.transforms import (axis_angle_matrix, make_pose, pq_from_pose, rotvec_to_matrix)
from tasks.objects import CupDims, HubDims, LugNutDims, ShelfDims, WheelDims
from tasks.generators.demo_script import DemoConfig, passage_exit

__all__ = ["tremor_and_drift", "collision_episodes", "wobble", "mocap_take"]

_HUB, _NUT, _WHEEL, _SHELF, _CUP = HubDims(), LugNutDims(), WheelDims(), ShelfDims(), CupDims()


def tremor_and_drift(t: np.ndarray, cfg: DemoConfig, rng: np.random.Generator):
    """The hand's tremor (position and rotation) and its slow drift (position), in the reference frame."""
    n = len(t)
    dp = np.zeros((n, 3))
    dr = np.zeros((n, 3))
    for _ in range(3):
        f = rng.uniform(*cfg.tremor_hz, size=3)
        ph = rng.uniform(0, 2 * np.pi, size=3)
        env = 0.6 + 0.4 * np.sin(2 * np.pi * rng.uniform(0.1, 0.4) * t + rng.uniform(0, 6.3))[:, None]
        dp += cfg.tremor_pos_m * env * np.sin(2 * np.pi * f * t[:, None] + ph)
        f = rng.uniform(*cfg.tremor_hz, size=3)
        dr += cfg.tremor_rot_rad * env * np.sin(2 * np.pi * f * t[:, None] + rng.uniform(0, 6.3, size=3))
    walk = np.cumsum(rng.normal(size=(n, 3)), axis=0)
    k = int(cfg.rate_hz * 1.5)
    kern = np.hanning(2 * k + 1)
    kern /= kern.sum()
    walk = np.stack([np.convolve(np.pad(walk[:, i], k, mode="edge"), kern, "valid") for i in range(3)], axis=1)
    walk -= walk.mean(axis=0)
    walk *= cfg.drift_pos_m / max(np.abs(walk).max(), 1e-12)
    return dp + walk, dr


def collision_episodes(task, path: np.ndarray, t: np.ndarray, engaged_spans, dp: np.ndarray, cfg: DemoConfig,
                        rng: np.random.Generator, clearance_m: float):
    """Slight-collision episodes in the last engaged span: the object pressed against the passage's wall
    for a moment (added to ``dp`` in place). Returns the episodes (for the truth file) and their frames."""
    n = len(path)
    episodes, pushed = [], []
    passage = passage_exit(task)
    axis = passage.axis
    for (a, b) in engaged_spans:
        inside = [i for i in range(a, b) if not passage.is_free(path[i])]
        if (a, b) != engaged_spans[-1] or len(inside) < 10:
            continue
        lo_i, hi_i = int(0.15 * len(inside)), int(0.85 * len(inside))
        for _ in range(cfg.n_collision_episodes):
            c = inside[int(rng.integers(lo_i, hi_i))]
            half = int(rng.uniform(0.06, 0.12) * cfg.rate_hz)
            # flat-topped (Tukey) window: pressed against the wall for a moment, not a one-frame spike
            u = np.linspace(-1.0, 1.0, 2 * half + 1)
            win = np.where(np.abs(u) < 0.5, 1.0, 0.5 * (1 + np.cos(np.pi * (np.abs(u) - 0.5) / 0.5)))
            if task.moving.name == "cup":  # pressed into the shelf board
                direction = np.array([0.0, 0.0, -1.0])
                amp = path[c, 2, 3] + rng.uniform(*cfg.collision_depth_m)
            else:  # pushed sideways against the stud(s)
                ang = rng.uniform(0, 2 * np.pi)
                direction = np.zeros(3)
                direction[(axis + 1) % 3], direction[(axis + 2) % 3] = np.cos(ang), np.sin(ang)
                amp = clearance_m + rng.uniform(*cfg.collision_depth_m)
            lo, hi = max(0, c - half), min(n, c + half + 1)
            dp[lo:hi] += (amp * win[lo - (c - half):hi - (c - half)])[:, None] * direction
            episodes.append({"time_s": float(t[c]), "offset_m": float(amp)})
            pushed.append(c)
    return episodes, pushed


def wobble(task, path: np.ndarray, t: np.ndarray, dr: np.ndarray, cfg: DemoConfig, rng: np.random.Generator) -> None:
    """A carried object sways slowly about every axis while the hand moves it, growing with the distance
    beyond the passage mouth (none inside the passage or at rest); added to ``dr`` in place."""
    passage = passage_exit(task)
    beyond = passage.free_side * (path[:, passage.axis, 3] - passage.value_m)
    near = np.clip(beyond / cfg.wobble_distance_m, 0.0, 1.0)
    speed = np.r_[0.0, np.linalg.norm(np.diff(path[:, :3, 3], axis=0), axis=1)] * cfg.rate_hz
    w = int(0.5 * cfg.rate_hz)
    moving = np.clip(np.convolve(speed, np.ones(w) / w, mode="same") / 0.05, 0.0, 1.0)  # full sway at 5 cm/s
    ramp = near * moving
    for k in range(3):
        f = rng.uniform(*cfg.wobble_hz)
        dr[:, k] += ramp * cfg.wobble_rot_rad * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))


def _occlusion_gaps(n: int, pushed: list, cfg: DemoConfig, rng: np.random.Generator):
    """Tracking gaps of the moving body, apart from each other and from the collision episodes (the
    demonstration must show them). Returns its valid mask (n,) and the gaps as (start, length)."""
    valid = np.ones(n, dtype=bool)
    gaps = []
    for _ in range(int(rng.integers(cfg.n_gaps[0], cfg.n_gaps[1] + 1))):
        L = int(rng.integers(cfg.gap_frames[0], cfg.gap_frames[1] + 1))
        for _try in range(50):  # separate gaps (merged ones would be longer than a real occlusion here)
            s0 = int(rng.integers(int(0.05 * n), n - L - int(0.05 * n)))
            if valid[max(0, s0 - 10):s0 + L + 10].all() and not any(s0 - 10 <= c < s0 + L + 10 for c in pushed):
                break
        else:
            continue
        valid[s0:s0 + L] = False
        gaps.append((s0, L))
    return valid, gaps


def mocap_take(task, task_name: str, T_ref_obj_true: np.ndarray, t: np.ndarray, pushed: list, cfg: DemoConfig,
                rng: np.random.Generator):
    """The Motive take a capture would give: a Z-up lab frame placed at random (written Y-up by
    write_motive), marker noise, occlusion gaps. Returns the take, ``T_lab_refbody`` and the gaps."""
    n = len(t)
    yaw = rng.uniform(-np.pi, np.pi)
    T_lab_sim = make_pose(axis_angle_matrix([0, 0, 1], yaw), [rng.uniform(-2, 2), rng.uniform(-2, 2), 0.0])
    T_lab_refbody = T_lab_sim @ task.T_world_refbody
    T_lab_obj = T_lab_refbody @ task.T_refbody_ref @ T_ref_obj_true

    def measured(T_true: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m = len(T_true)
        P = T_true[:, :3, 3] + rng.normal(scale=cfg.marker_noise_pos_m, size=(m, 3))
        noise = rotvec_to_matrix(rng.normal(scale=cfg.marker_noise_rot_rad / np.sqrt(3), size=(m, 3)))
        R = np.einsum("nij,njk->nik", T_true[:, :3, :3], noise)
        _, Q = pq_from_pose(_make_pose_batch(R, P))
        return P, Q

    P_obj, Q_obj = measured(T_lab_obj)
    P_ref, Q_ref = measured(np.repeat(T_lab_refbody[None], n, axis=0))
    valid_obj, gaps = _occlusion_gaps(n, pushed, cfg, rng)
    valid_ref = np.ones(n, dtype=bool)
    s0 = int(rng.integers(n // 4, 3 * n // 4))
    valid_ref[s0:s0 + int(rng.integers(5, 12))] = False
    frames = np.arange(n)
    err = lambda: rng.uniform(0.0002, 0.0006, n)  # noqa: E731
    bodies = {}
    for name, P, Q, v, bid in ((task.mocap_moving_name, P_obj, Q_obj, valid_obj, "1"),
                               (task.mocap_reference_name, P_ref, Q_ref, valid_ref, "2")):
        bodies[name] = RigidBodyTrack(name=name, frames=frames, times_s=t, positions_m=np.where(v[:, None], P, np.nan),
                                      quaternions_xyzw=np.where(v[:, None], Q, np.nan), valid=v,
                                      mean_marker_error_m=np.where(v, err(), np.nan), body_id=bid)
    take = Take(bodies=bodies, metadata=TakeMetadata(format="motive", version="1.23", take_name=f"{task_name} demo",
                                                     capture_rate_hz=cfg.rate_hz, export_rate_hz=cfg.rate_hz,
                                                     units="mm", up_axis="y"))
    return take, T_lab_refbody, gaps


def _make_pose_batch(R: np.ndarray, P: np.ndarray) -> np.ndarray:
    T = np.zeros((len(R), 4, 4))
    T[:, :3, :3] = R
    T[:, :3, 3] = P
    T[:, 3, 3] = 1.0
    return T
