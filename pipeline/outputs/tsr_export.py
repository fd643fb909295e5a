"""The learned constraints as standard TSR files: the layout of personalrobotics' ``tsr`` library (on PyPI
as ``sstsr``: ``TSR(T0_w, Tw_e, Bw)``, ``TSRChain``), loadable with ``tsr.TSRChain.from_yaml``.

Every TSR is placed in the task's world frame and constrains the robot's tool frame: the grasp is folded
in as ``Tw_e`` (a tool pose ``T_world_tool`` is in the exported TSR exactly when the object pose
``T_world_tool @ T_tool_object`` is in the learned one). The file holds one single-TSR chain for the pose
constraint (a constraint on the whole path, the paper's Section 4.1) and one per segment of the
demonstration for the guiding TSRs (Section 4.4; ``null`` for a free segment), in the order the planner
visits them. The library takes finite bounds only: an unbounded rotation is written as [-pi, pi], an
unbounded translation as [-1000, 1000] m (:data:`UNBOUNDED_M`), which no task comes near.
"""
from __future__ import annotations

import json
from enum import StrEnum
from pathlib import Path

import numpy as np
import yaml

from mocap_io.atomic import atomic_write_text
from mocap_io.transforms import inv_pose
from pipeline.learning.learn import LearnedConstraints
from pipeline.core.tsr import TSR, tsr_to_dict

__all__ = ["ExportFormat", "UNBOUNDED_M", "tool_tsr", "export_document", "write_export"]

#: what an unbounded translation becomes in the tsr library's layout, which takes finite bounds only
UNBOUNDED_M = 1000.0


class ExportFormat(StrEnum):
    SSTSR_YAML = "sstsr-yaml"  # the tsr library's YAML (each chain: TSRChain.to_yaml's layout)
    SSTSR_JSON = "sstsr-json"  # the same document as JSON
    JSON = "json"  # this project's TSR dicts (learned.json's layout, +-inf as null), world frame


def tool_tsr(t: TSR, T_world_frame: np.ndarray, T_tool_object: np.ndarray) -> TSR:
    """``t`` (on object poses in some frame) as a TSR on world-frame tool poses: ``T0_w`` moved into the
    world by ``T_world_frame``, the grasp folded into ``Tw_e``."""
    return TSR(np.asarray(T_world_frame) @ t.T0_w, t.Tw_e @ inv_pose(T_tool_object), t.Bw)


def _sstsr_dict(t: TSR) -> dict:
    B = np.array(t.Bw, dtype=float)
    B[3:][~np.isfinite(B[3:]).all(axis=1)] = [-np.pi, np.pi]  # an unbounded angle: the whole circle
    B[:3] = np.clip(B[:3], -UNBOUNDED_M, UNBOUNDED_M)
    return {"T0_w": t.T0_w.tolist(), "Tw_e": t.Tw_e.tolist(), "Bw": B.tolist()}


def export_document(task, learned: LearnedConstraints, fmt: ExportFormat = ExportFormat.SSTSR_YAML) -> dict:
    """The export of ``learned`` for ``task`` (its world frame, reference frame and grasp) as a dict."""
    as_tsr = tsr_to_dict if ExportFormat(fmt) is ExportFormat.JSON else _sstsr_dict
    pose = tool_tsr(learned.pose_constraint_world, np.eye(4), task.T_tool_object)
    guiding = []
    t = learned.times_s
    for (s, e), g in learned.guiding_ref:
        chain = None if g is None else {"tsrs": [as_tsr(tool_tsr(g, task.T_world_ref, task.T_tool_object))]}
        guiding.append({"segment": [int(s), int(e)], "time_s": [float(t[s]), float(t[min(e, len(t)) - 1])],
                        "chain": chain})
    return {"format": "lfd-narrow-passages TSR export 1", "task": task.name, "frame": "world",
            "constrained_frame": "tool (r_gripper_tool_frame); Tw_e folds in the grasp T_tool_object",
            "units": "m, rad", "T_tool_object": np.asarray(task.T_tool_object).tolist(),
            "pose_constraint": {"tsrs": [as_tsr(pose)]}, "guiding": guiding}


def write_export(path: Path, task, learned: LearnedConstraints, fmt: ExportFormat | str) -> Path:
    """Write the export of ``learned`` for ``task`` to ``path`` in ``fmt``, atomically."""
    fmt = ExportFormat(fmt)
    doc = export_document(task, learned, fmt)
    if fmt is ExportFormat.SSTSR_YAML:
        text = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=120)
    else:
        text = json.dumps(doc, indent=1, allow_nan=False)
    return atomic_write_text(path, text)
