"""``python -m mocap_io``: convert a mocap export to the canonical pose CSV, or describe it."""
from __future__ import annotations

import argparse
import logging
import os
import sys

from mocap_io import FORMATS, MocapFormatError, read, write_canonical
from mocap_io.bags import is_bag
from mocap_io.c3d import is_c3d

__all__ = ["main"]

EPILOG = """examples:
  python -m mocap_io info take.csv
  python -m mocap_io convert take.csv --out poses.csv
  python -m mocap_io convert nexus.csv --out poses.csv --format vicon --units mm
  python -m mocap_io convert take.csv --out nut.csv --body lug_nut
  python -m mocap_io info run.mcap                      # a ROS bag: its topics, rates and bodies
  python -m mocap_io convert run.bag --out poses.csv --topic /tf --frame world
  python -m mocap_io info trial.c3d --body peg=M1,M2,M3       # markers to a rigid body, with the fit residuals

The canonical CSV has the header time,body,x,y,z,qx,qy,qz,qw: metres, a Z-up right-handed world,
scalar-last quaternions, one row per body per exported frame, empty pose cells where occluded.
Exit codes: 0 done, 2 bad input (the message names the file, row and problem)."""


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m mocap_io", description=__doc__, epilog=EPILOG,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True, metavar="{convert,info}")

    def common(p):
        p.add_argument("input", metavar="INPUT", help="the mocap export (Motive, Vicon Nexus, Qualisys, ROS1, ROS2, TUM "
                       "CSV; a ROS bag: .bag, .db3, .mcap or a bag folder)")
        p.add_argument("--format", default="auto", choices=("auto",) + FORMATS,
                       help="the export format (default: detected from the content)")
        p.add_argument("--up", choices=("y", "z"), default=None,
                       help="the up axis of the source world (default: y for Motive, z for the others); converted to Z-up")
        p.add_argument("--units", choices=("m", "cm", "mm", "auto"), default=None,
                       help="length unit of the file, needed when it does not say (auto: guess from magnitudes)")
        p.add_argument("--topic", action="append", default=None, metavar="TOPIC",
                       help="a ROS bag: read only this topic (repeatable; /tf includes /tf_static)")
        p.add_argument("--frame", default=None, help="a ROS bag: the fixed frame /tf chains resolve to "
                       "(default: the root of the tree)")
        p.add_argument("--body", action="append", default=None, metavar="NAME[=M1,M2,M3,...]",
                       help="convert: only this rigid body (repeatable); a C3D file: NAME=M1,M2,M3 makes body NAME "
                       "of those markers (default: by label prefix, Body:Marker)")
        p.add_argument("--residual-tol-mm", type=float, default=None,
                       help="a C3D file: a frame whose marker fit leaves more than this RMS residual is a gap (default 5)")

    c = sub.add_parser("convert", help="write the canonical pose CSV", description="Write the canonical pose CSV.")
    common(c)
    c.add_argument("--out", required=True, metavar="OUTPUT.csv", help="output file (written atomically)")
    i = sub.add_parser("info", help="print format, bodies, rates, units, tracking", description="Describe a take.")
    common(i)
    return ap


def _info(take) -> None:
    md = take.metadata
    print(f"file      {md.source_path}")
    print(f"format    {md.format} {md.version}".rstrip())
    print(f"rates     capture {md.capture_rate_hz:g} Hz, export {md.export_rate_hz:g} Hz")
    print(f"times     from the {md.time_source or 'file'}")
    print(f"units     {md.units or '?'} ({md.units_source}); up axis {md.up_axis} (converted to Z-up)")
    print(f"rotation  {md.rotation_type or '-'}")
    if not take.bodies:
        print("bodies    none: the file has no rigid body" + (f" ({len(take.markers)} markers)" if take.markers else ""))
    for b in take.bodies.values():
        n = len(b.times_s)
        dur = b.times_s[-1] - b.times_s[0] if n else 0.0
        print(f"body      {b.name!r}: {n} frames, {dur:.3f} s from {b.times_s[0] if n else 0:.3f} s, "
              f"tracked {b.tracked_fraction:.1%}, longest gap {b.longest_gap_frames} frames ({b.longest_gap_s:.3f} s)")
    runs: dict[str, list[tuple[int, int]]] = {}
    for name, first, count in md.frozen_runs:
        runs.setdefault(name, []).append((first, count))
    for name, rr in runs.items():
        first, count = max(rr, key=lambda r: r[1])
        print(f"frozen    {name!r}: {len(rr)} run{'s' if len(rr) > 1 else ''} of identical poses, "
              f"{sum(c for _, c in rr)} frames (longest {count} from frame {first})")
    for n in md.notes:
        print(f"note      {n}")


def _extra(a) -> dict:
    """The options of one kind of file (a bag's topics and frame, a C3D file's bodies and tolerance), refused
    for any other; ``a.body`` keeps the bodies to convert."""
    bag = {k: v for k, v in (("topics", a.topic), ("frame", a.frame)) if v is not None}
    defs = [b for b in a.body or [] if "=" in b]
    a.body = [b for b in a.body or [] if "=" not in b] or None
    c3d = {}
    if defs:
        c3d["bodies"] = {}
        for d in defs:
            name, _, labels = d.partition("=")
            markers = [m.strip() for m in labels.split(",") if m.strip()]
            if not name.strip() or not markers:
                raise MocapFormatError(a.input, f"--body {d!r}: give NAME=M1,M2,M3")
            c3d["bodies"][name.strip()] = markers
    if a.residual_tol_mm is not None:
        if not a.residual_tol_mm > 0:
            raise MocapFormatError(a.input, f"--residual-tol-mm {a.residual_tol_mm:g} must be positive")
        c3d["residual_tol_m"] = a.residual_tol_mm / 1000.0
    if bag and not is_bag(a.input):
        raise MocapFormatError(a.input, f"--{'topic' if a.topic else 'frame'} applies to ROS bags only")
    if c3d and not is_c3d(a.input):
        raise MocapFormatError(a.input, f"--{'body NAME=...' if defs else 'residual-tol-mm'} applies to C3D files only")
    return {**bag, **c3d}


def _warn(take) -> None:
    for w in take.metadata.warnings:
        print(f"warning: {take.metadata.source_path}: {w}", file=sys.stderr)


def main(argv=None) -> int:
    a = _parser().parse_args(argv)
    lib = logging.getLogger("mocap_io")  # the warnings are printed below, once, as "warning:" lines
    lib.addHandler(logging.NullHandler())
    lib.propagate = False
    try:
        take = read(a.input, format=a.format, up=a.up, units=a.units, markers=a.cmd == "info", **_extra(a))
        if a.cmd == "info":
            _warn(take)
            _info(take)
            return 0
        if not take.bodies:
            raise MocapFormatError(a.input, "no rigid body in the file: nothing to convert"
                                   + (f" (it has {len(take.markers)} markers only)" if take.markers else ""))
        if a.body:
            missing = [b for b in a.body if b not in take.bodies]
            if missing:
                raise MocapFormatError(a.input, f"no rigid body named {missing[0]!r}; bodies: {', '.join(take.body_names)}")
        out = write_canonical(take, a.out, a.body)
        _warn(take)  # after the output: a failing run prints its one error line and nothing else
        n = sum(len(take.body(b).times_s) for b in (a.body or take.body_names))
        print(f"wrote {out}: {n} rows, bodies {', '.join(a.body or take.body_names)}")
        return 0
    except MocapFormatError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `info ... | head`: the reader left, nothing to report
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as e:
        print(f"error: {a.input}: {e.strerror or e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
