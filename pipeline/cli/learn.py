"""Learn a task's pose constraint and guiding TSRs from its demonstration (Li & Berenson 2016, Sec. 4).

Writes DIR/learned.json, DIR/ratio.png (feasible-sample ratio, TVD, staircase, segments) and DIR/tsr.png
(the guiding TSRs' position bounds with the demonstrated path)."""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

from tasks import TASK_NAMES, demo_truth_path, resolve_task
from pipeline.learning.cache import more_demonstrations
from pipeline.learning.demonstration import load_demonstration
from pipeline.core.errors import PipelineError
from pipeline.learning.learn import LearnConfig, learn
from pipeline.outputs.plots import plot_ratio, plot_tsrs
from pipeline.learning.reachability import tsr_reachability
from pipeline.outputs.recording import write_recording

__all__ = ["main"]

# no tqdm monitor thread: the exploration forks its helper only from a process with one thread
tqdm.monitor_interval = 0


def _demonstrations(task, a) -> tuple:
    """The first demonstration and the further ones: the ``--demo`` files, else the task file's."""
    demo = load_demonstration(task, a.demo and a.demo[0], a.moving_body, a.reference_body)
    if a.demo:
        return demo, tuple(load_demonstration(task, f, a.moving_body, a.reference_body) for f in a.demo[1:])
    return demo, tuple(d for d, _ in more_demonstrations(task))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="lfd-learn", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("task", metavar="TASK", help=f"a task file or a built-in task: {', '.join(TASK_NAMES)}")
    ap.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    ap.add_argument("--demo", type=Path, action="append", default=None, metavar="FILE.csv", help="a mocap export "
                    "(default: the task's demonstrations); repeat it for several demonstrations of the task")
    ap.add_argument("--moving-body", default=None, help="rigid body name of the moving object in --demo")
    ap.add_argument("--reference-body", default=None, help="rigid body name of the reference object in --demo")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2, help="exploration worker processes (default 2)")
    ap.add_argument("--record", action="store_true", help="also write run.rrd, a 3D recording (scene, demonstration, "
                    "the samples of Fig. 4, the guiding TSRs) for the Rerun viewer")
    a = ap.parse_args(argv)
    if a.workers < 1:
        ap.error("--workers must be at least 1")
    try:
        task = resolve_task(a.task)
    except PipelineError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    # a transfer variant learns from its paper task's demonstration, in that task's scene (Section 5.3); the
    # constraints are in the reference frame and the planner places them through the variant's frame
    learn_task = task.learn_task if a.demo is None else task
    if learn_task is not task:
        print(f"{task.name} is a transfer variant: learning from {learn_task.name}'s demonstration and scene")
    t0 = time.time()
    try:
        demo, more = _demonstrations(task, a)
        print(f"demonstration: {len(demo)} poses, {demo.times_s[0]:.2f}-{demo.times_s[-1]:.2f} s of {demo.source}"
              + "".join(f"; and {len(d)} poses of {d.source}" for d in more))
        cfg = replace(LearnConfig(), exploration=replace(LearnConfig().exploration, n_workers=a.workers))
        with tqdm(total=len(demo), desc="exploring", unit="pose", dynamic_ncols=True, disable=None) as bar:
            L = learn(learn_task, demo, cfg, np.random.default_rng(a.seed),
                      progress=lambda done, total: bar.update(done - bar.n), more=more)
        reach = tsr_reachability(task, L, np.random.default_rng(a.seed + 1))
        L.meta["tsr_reachable_fraction"] = reach
    except (PipelineError, KeyError) as e:  # an unreadable take is a TakeFileError
        print(f"error: {e}", file=sys.stderr)
        return 2
    a.out.mkdir(parents=True, exist_ok=True)
    L.save(a.out / "learned.json")
    passage = None
    if a.demo is None and demo_truth_path(learn_task).exists():
        passage = json.loads(demo_truth_path(learn_task).read_text())["passage_time_s"]
    plot_ratio(L, a.out / "ratio.png", passage)
    plot_tsrs(L, a.out / "tsr.png")
    if a.record:
        write_recording(a.out / "run.rrd", learn_task, L)
    segs = ", ".join(f"[{L.times_s[s]:.2f}, {L.times_s[min(e, len(L.times_s) - 1)]:.2f}] s "
                     f"{'free' if tsr is None else 'TSR'}" for (s, e), tsr in L.guiding_ref)
    print(f"{task.name}: {len(L.segments)} segments: {segs}")
    print("reachable fraction of each guiding TSR (IK with the grasp): " +
          ", ".join("free" if r is None else f"{r:.0%}" for r in L.meta["tsr_reachable_fraction"]))
    print(f"learning {L.timings_s['total']:.1f} s ({', '.join(f'{k} {v:.1f}' for k, v in L.timings_s.items() if k != 'total')}), "
          f"{L.meta['n_checks']} collision checks; wrote {a.out}/learned.json, ratio.png, tsr.png"
          + (", run.rrd" if a.record else "") + " "
          f"({time.time() - t0:.1f} s wall)")
    return 0

