"""The Rerun recording, read back with Rerun's own reader: every entity is there."""
import re
from pathlib import Path

import numpy as np
import pytest

from pipeline.learning.learn import load_learned
from pipeline.outputs.recording import write_recording
from tasks import get_task

rr_chunk = pytest.importorskip("rerun.chunk")
ROOT = Path(__file__).resolve().parents[3]


def entities(path: Path) -> set[str]:
    schema = str(rr_chunk.RrdReader(str(path)).store().schema())
    return set(re.findall(r"Entity path: (\S+)", schema))


def test_the_recording_holds_the_scene_the_demo_fig4_the_tsrs_and_the_motion(tmp_path, learned_dir):
    task = get_task("insert_nut_lower_right")  # a transfer task: an obstacle-free scene of its own frames
    learned = load_learned(learned_dir("insert_nut") / "insert_nut" / "learned.json")
    T = np.einsum("ij,njk->nik", task.T_world_ref, learned.T_ref_obj)
    times = np.linspace(0.0, 2.0, len(T))
    out = write_recording(tmp_path / "run.rrd", task, learned, planned_T_world_obj=T[::5], executed=(times, T))
    got = entities(out)
    i = int(np.argmin(learned.ratios))
    n_tsr = sum(g is not None for _, g in learned.guiding_ref)
    want = {"/world/reference", "/demo/path", "/demo/poses", "/plan/path", "/execution/object", "/execution/trace",
            f"/exploration/pose_{i}/connected", f"/exploration/pose_{i}/feasible", f"/exploration/pose_{i}/colliding"}
    assert want <= got, want - got
    assert len([e for e in got if e.startswith("/guiding/segment_")]) == n_tsr
    assert [p.name for p in tmp_path.iterdir()] == ["run.rrd"]  # written atomically, no leftovers
