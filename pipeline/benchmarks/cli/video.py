"""The video's encoding cost: H.264 (browser-playable) against OpenCV's mp4v on the same frames."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from mocap_io.atomic import atomic_write_text
from pipeline.benchmarks.video import video_benchmark


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--task", default="hang_tire")
    ap.add_argument("--frames", type=int, default=180, help="frames per video (default 180: the main job's)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", type=Path, default=Path("results/video.json"))
    a = ap.parse_args(argv)
    r = video_benchmark(a.task, a.frames, a.repeats)
    atomic_write_text(a.out, json.dumps(r, indent=1) + "\n")
    e = r["encode_s"]
    print(f"{a.frames} frames {r['size_wh'][0]}x{r['size_wh'][1]}: h264 {e['h264']['median']:.2f} s "
          f"({r['file_bytes']['h264'] // 1024} KiB), mp4v {e['mp4v']['median']:.2f} s "
          f"({r['file_bytes']['mp4v'] // 1024} KiB), median ratio {r['h264_over_mp4v_median']:.2f}")
    x = r["execution_with_video_s"]
    print(f"execution stage with video: h264 {x['h264']['median']:.1f} s, mp4v {x['mp4v']['median']:.1f} s "
          f"(median ratio {r['execution_h264_over_mp4v_median']:.3f}); wrote {a.out}")
    return 0
