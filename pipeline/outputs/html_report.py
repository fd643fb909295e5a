"""``report.html``: one page per run that opens from the file system, with no server and no internet.

The page shows the task, robot, seed, commit and outcome; the video (an HTML5 ``<video>`` of the H.264
``execution.mp4``) and the keyframes; the feasible-sample ratio (the paper's Fig. 5a) and the TSR plot;
the learned constraints (segments, their times, their TSR bounds, the pose constraint); planning,
retiming and execution numbers with the stage timings; and links to every file of the run. Everything is
referenced by relative paths, and the styles are inline.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mocap_io.atomic import atomic_write_text
from pipeline.outputs.html import Raw, escape as _e, page, table as _table

__all__ = ["write_run_page"]

def _bounds(Bw) -> str:
    B = np.asarray(Bw, dtype=float)
    names = ("x", "y", "z", "roll", "pitch", "yaw")
    parts = []
    for n, (lo, hi) in zip(names, B):
        if not (np.isfinite(lo) or np.isfinite(hi)):
            parts.append(f"{n} free")
        elif n in ("x", "y", "z"):
            parts.append(f"{n} [{lo * 1000:.1f}, {hi * 1000:.1f}] mm")
        else:
            parts.append(f"{n} [{np.degrees(lo):.1f}, {np.degrees(hi):.1f}] deg")
    return ", ".join(parts)


def _constraints_section(learned) -> str:
    if learned is None:
        return "<p>No learned constraints (the run stopped before learning).</p>"
    t = learned.times_s
    rows = []
    for k, ((s, e), tsr) in enumerate(learned.guiding_ref):
        level = float(np.mean(learned.ratios[s:e])) if e > s else float("nan")
        rows.append([k, f"{t[s]:.2f}-{t[min(e, len(t)) - 1]:.2f} s", e - s, level,
                     "free" if tsr is None else "guiding TSR", "" if tsr is None else _bounds(tsr.Bw)])
    return ("<p>Segments of the demonstration and their guiding TSRs, in the reference object's frame "
            "(Sections 4.3-4.4):</p>"
            + _table(rows, ["segment", "demonstration time", "poses", "mean feasible ratio", "stage", "bounds"])
            + f"<p>Pose constraint, in the world frame (Section 4.1): {_e(_bounds(learned.pose_constraint_world.Bw))}.</p>"
            + _evidence_table(learned))


#: what each source of a pose-constraint bound means (pipeline.learning.pose_evidence)
_SOURCES = {"geometry": "the geometry, everywhere", "passage": "the geometry in the passage; habit outside it",
            "habit": "the demonstrator's habit only"}


def _evidence_table(learned) -> str:
    """Which bounds of the pose constraint the geometry needs (probes turned past each bound)."""
    ev = learned.meta.get("pose_evidence")
    if not ev:
        return ""
    rows = [[b["dim"], f"[{b['lo_deg']:.1f}, {b['hi_deg']:.1f}]", f"{b['hi_deg'] - b['lo_deg']:.1f}",
             f"{100 * b['passage_infeasible_share']:.0f} %",
             "no such poses" if b["outside_infeasible_share"] is None else f"{100 * b['outside_infeasible_share']:.0f} %",
             _SOURCES.get(b["source"], b["source"])] for b in ev]
    probe = ev[0]["probe_deg"]
    return (f"<p>What each bound of the pose constraint comes from: the object turned {probe:.0f} deg past it at "
            "the demonstrated poses, and the share of those turns that collide with the scene. Where only the "
            "passage needs a bound, <code>--pose-constraint passage</code> keeps it there and frees the "
            "orientation elsewhere.</p>"
            + _table(rows, ["angle", "bounds (deg)", "demonstrated width (deg)", "collide in the passage",
                            "collide outside it", "comes from"]))


def _numbers_section(rep) -> str:
    rows = []
    if rep.planning is not None:
        p = rep.planning
        v = p.stats.get("validation", {})
        rows += [["planning", "method", str(p.method)], ["planning", "status", str(p.status)],
                 ["planning", "pose constraint held", p.stats.get("pose_scope", "task")],
                 ["planning", "time (s)", p.time_s], ["planning", "validation checks", v.get("n_checks", "")]]
        if p.reason:
            rows.append(["planning", "reason", p.reason])
    if rep.retiming is not None:
        r = rep.retiming
        rows += [["retiming", "retimer", str(r.retimer)], ["retiming", "trajectory (s)", r.duration_s]]
        for k, x in (r.limit_ratios or {}).items():
            label = "position beyond the limits (rad)" if k == "position_excess_rad" else f"largest {k} / limit"
            rows.append(["retiming", label, x])
    labels = {"trajectory_s": "robot's motion (s)", "demo_duration_s": "demonstration (s)",
              "duration_ratio": "motion / demonstration", "object_path_m": "object's path, robot (m)",
              "demo_path_m": "object's path, demonstration (m)", "path_ratio": "path / demonstration's"}
    rows += [["motion", labels.get(k, k), "" if v is None else v] for k, v in (getattr(rep, "motion", None) or {}).items()]
    if rep.execution is not None and rep.execution.metrics is not None:
        m = rep.execution.metrics
        for k in ("goal_error_mm", "goal_error_deg", "rest_error_mm", "rest_error_deg", "max_penetration_mm",
                  "max_tilt_deg", "max_tracking_error_rad", "arm_scene_contact_steps", "simulated_s"):
            x = getattr(m, k)
            if x is not None:
                rows.append(["execution", k.replace("_", " "), x])
        if rep.execution.reason:
            rows.append(["execution", "reason", rep.execution.reason])
    timing = [[k, v] for k, v in rep.timings_s.items()]
    return (_table(rows, ["stage", "quantity", "value"]) + "<p>Stage timings (s):</p>"
            + _table(timing, ["stage", "seconds"]))


def _media_section(rep, out: Path) -> str:
    parts = []
    video = rep.artefacts.get("video")
    if video and Path(video).exists():
        codec = rep.execution.video_codec if rep.execution else None
        note = "" if codec in (None, "h264") else (f"<p>The video is {_e(codec)} (no H.264 encoder was found): "
                                                   "open it in VLC or mpv.</p>")
        parts.append(f'<h2>Execution</h2><video controls muted preload="auto" src="{_e(_rel(video, out))}" '
                     f'width="640"></video>{note}')
    keys = rep.artefacts.get("keyframes")
    if keys and Path(keys).exists():
        parts.append(f'<p>Keyframes:</p><img alt="keyframes" src="{_e(_rel(keys, out))}">')
    plots = [(k, t) for k, t in (("ratio_plot", "Feasible-sample ratio (Fig. 5a)"), ("tsr_plot", "Guiding TSRs"))
             if rep.artefacts.get(k) and Path(rep.artefacts[k]).exists()]
    if plots:
        parts.append("<h2>Learned constraints</h2><div class=\"row\">" + "".join(
            f'<div><p>{_e(t)}</p><img alt="{_e(k)}" src="{_e(_rel(rep.artefacts[k], out))}"></div>' for k, t in plots)
            + "</div>")
    return "\n".join(parts)


def _rel(path, out: Path) -> str:
    p = Path(path)
    try:
        return p.resolve().relative_to(out.resolve()).as_posix()
    except ValueError:
        return p.resolve().as_uri()


def write_run_page(rep, learned, out_dir: Path, robot: str, seed: int, commit: str) -> Path:
    """Write ``out_dir/report.html`` for the run report ``rep`` (a :class:`pipeline.run.RunReport`) and
    its learned constraints (None when the run stopped before learning); atomically."""
    out = Path(out_dir)
    verdict = ('<span class="ok">success</span>' if rep.success else
               f'<span class="bad">failed at {_e(rep.failed_stage or "?")}</span>: {_e(rep.reason)}')
    facts = _table([["task", rep.task], ["robot", robot], ["seed", seed], ["commit", commit],
                    ["outcome", Raw(verdict)]])
    files = sorted({k: v for k, v in rep.artefacts.items() if Path(v).exists()}.items())
    links = "<ul>" + "".join(f'<li><a href="{_e(_rel(v, out))}">{_e(Path(v).name)}</a> ({_e(k)})</li>'
                             for k, v in files) + "</ul>"
    body = (f"<h1>{_e(rep.task)}</h1>{facts}{_media_section(rep, out)}"
            f"<h2>Constraints</h2>{_constraints_section(learned)}<h2>Numbers</h2>{_numbers_section(rep)}"
            f"<h2>Files</h2>{links}")
    return atomic_write_text(out / "report.html", page(f"{rep.task}: run report", body))
