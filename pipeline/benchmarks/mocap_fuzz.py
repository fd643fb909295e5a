"""Mutation fuzzing of ``python -m mocap_io``: real and generated exports, mutated the ways that found bugs
before (stray quotes in big files, huge and blank integers, swapped descriptor rows, duplicate names, zero
data rows, all-equal times, unit flags on fixed-unit formats), each run through the command line in this
process and judged by :func:`judge`.

Every case must end one of two ways: exit 0 with a canonical CSV that passes the checks of
:func:`check_output` and nothing on stderr but ``warning:`` lines, or exit 2 with one ``error:`` line naming
the file and no output file. Anything else (a traceback, a Python warning, a wrong output) is a finding.
"""
from __future__ import annotations

import contextlib
import io
import re
import traceback
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from mocap_io import RigidBodyTrack, Take, TakeMetadata, write_motive
from mocap_io.__main__ import main

__all__ = ["Case", "Verdict", "sources", "mutate", "judge", "check_output", "OPS"]

GARBAGE = ["", "nan", "abc", "1e999", "-", '"', ",,,", "\t", "Frame", "Rigid Body", "1.23", "0", "ä€", "1e19",
           "9" * 400, "-1", "2147483648", "1e305", " ", "0x10", "1_000"]
HUGE_INTS = ["1e19", "9" * 40, "9" * 400, "", " ", "-1", "2147483648", "18446744073709551616", "1.5", "nan"]
OPS = ("drop", "dup", "cell", "truncate", "delcell", "insert", "quote", "huge_int", "swap_header", "dup_name",
       "zero_rows", "equal_times", "wide_blank", "blank_stamp")
#: how the mutated text is written: its line ends (one kind, or mixed line by line, lone CRs included), a
#: UTF-8 byte-order mark, another encoding
BYTE_OPS = ("mixed_eol", "bom", "latin1", "utf16")


@dataclass(frozen=True)
class Case:
    name: str  # file name (its suffix matters to no reader: formats are detected from the content)
    data: bytes
    args: tuple[str, ...] = ()
    ops: tuple[str, ...] = ()
    bodies: int | None = None  # rigid bodies the header still declares (None: not known from the header)


@dataclass(frozen=True)
class Verdict:
    ok: bool
    kind: str  # "exit0", "exit2", "traceback", "warning", "wrong-output", "bad-error", "left-output"
    detail: str = ""


def _qtm(rng: np.random.Generator, n: int = 40, names=("cup", "shelf")) -> str:
    per = "X\tY\tZ\tRoll\tPitch\tYaw\tResidual\t" + "\t".join(f"Rot[{k}]" for k in range(9))
    lines = [f"NO_OF_FRAMES\t{n}", "NO_OF_CAMERAS\t8", f"NO_OF_BODIES\t{len(names)}", "FREQUENCY\t100",
             "DATA_INCLUDED\t6D", "BODY_NAMES\t" + "\t".join(names), "Frame\tTime\t" + "\t".join([per] * len(names))]
    for f in range(n):
        cells = [str(f + 1), f"{f / 100:.3f}"]
        for _ in names:
            R = Rotation.from_rotvec(rng.normal(0, 0.3, 3)).as_matrix()
            cells += [f"{v:.3f}" for v in rng.uniform(-500, 500, 3)] + ["0", "0", "0", "0.5"]
            cells += [f"{v:.6f}" for v in R.T.reshape(9)]
        lines.append("\t".join(cells))
    return "\n".join(lines) + "\n"


def _vicon(rng: np.random.Generator, n: int = 40) -> str:
    lines = ["Segments", "100", ",,S:Hub,,,,,,S:Nut,,,,,", "Frame,Sub Frame,RX,RY,RZ,TX,TY,TZ,RX,RY,RZ,TX,TY,TZ",
             ",,deg,deg,deg,mm,mm,mm,deg,deg,deg,mm,mm,mm"]
    for f in range(n):
        v = np.concatenate([rng.normal(0, 20, 3), rng.uniform(-500, 500, 3), rng.normal(0, 20, 3),
                            rng.uniform(-500, 500, 3)])
        lines.append(",".join([str(f + 1), "0"] + [f"{x:.4f}" for x in v]))
    return "\r\n".join(lines) + "\r\n"


def _tum(rng: np.random.Generator, n: int = 40) -> str:
    q = Rotation.random(n, random_state=int(rng.integers(1 << 30))).as_quat()
    rows = [f"{1000 + k / 30:.6f} " + " ".join(f"{v:.6f}" for v in np.concatenate([rng.normal(0, 1, 3), q[k]]))
            for k in range(n)]
    return "# timestamp tx ty tz qx qy qz qw\n" + "\n".join(rows) + "\n"


def _big_motive(rng: np.random.Generator, tmp: Path, n: int = 2500) -> str:
    frames = np.arange(n)
    bodies = {}
    for k, name in enumerate(["hub", "lug nut"]):
        valid = rng.random(n) > 0.05
        P = np.where(valid[:, None], rng.uniform(-1, 1, (n, 3)), np.nan)
        Q = np.where(valid[:, None], Rotation.random(n, random_state=k).as_quat(), np.nan)
        bodies[name] = RigidBodyTrack(name, frames, frames / 120.0, P, Q, valid, np.full(n, 1e-4), body_id=str(k + 1))
    take = Take(bodies=bodies, metadata=TakeMetadata(format="motive", capture_rate_hz=120.0, export_rate_hz=120.0))
    path = write_motive(take, tmp / "big_source.csv", units="mm")
    text = path.read_text()
    path.unlink()
    return text


def sources(data_dir: Path, rng: np.random.Generator, tmp: Path) -> list[tuple[str, str, int | None]]:
    """(name, text, rigid bodies its header declares or None) of the files to mutate: the real exports
    under ``data_dir`` (small ones) and generated QTM, Vicon Segments, TUM and a big (> 128 kB) Motive
    take."""
    out = [(p.name, p.read_text(encoding="utf-8-sig")) for p in sorted(Path(data_dir).glob("*.csv"))
           if p.stat().st_size < 200_000]
    out += [("take_6D.tsv", _qtm(rng)), ("segments.csv", _vicon(rng)), ("traj.txt", _tum(rng)),
            ("big_take.csv", _big_motive(rng, tmp))]
    declared = {"take_6D.tsv": 2, "segments.csv": 2, "big_take.csv": 2}
    return [(n, t, declared.get(n, _motive_bodies(t))) for n, t in out]


def _motive_bodies(text: str) -> int | None:
    """Rigid bodies of a Motive header, counted from its Type, Name and ID rows (None for other formats)."""
    if not text.startswith("Format Version"):
        return None
    rows = [r.split(",") for r in text.splitlines()[1:6]]
    types = next((r for r in rows if len(r) > 2 and "Rigid Body" in r), [])
    k = rows.index(types) if types else 0
    names, ids = (rows[k + 1], rows[k + 2]) if types and k + 2 < len(rows) else ([], [])
    return len({(names[j], ids[j]) for j, t in enumerate(types) if t == "Rigid Body" and j < len(ids)})


def _sep(line: str) -> str:
    return "\t" if "\t" in line else ("," if "," in line else " ")


def _header_len(lines: list[str]) -> int:
    """Index of the first data-looking row (starts with a number), for mutations aimed at the data."""
    num = [bool(re.match(r"^\s*[-+]?\d", line)) for line in lines]
    for i in range(1, len(lines)):
        if num[i] and (i + 1 == len(lines) or num[i + 1]):  # a rate row alone (Vicon) is header
            return i
    return min(len(lines), 1)


def _apply(op: str, lines: list[str], rng: np.random.Generator) -> list[str]:
    if not lines:
        return lines
    h = _header_len(lines)
    i = int(rng.integers(0, len(lines)))
    d = int(rng.integers(min(h, len(lines) - 1), len(lines)))  # a data row
    if op in ("drop", "dup", "truncate", "cell", "delcell", "insert") and i < h or op == "swap_header":
        lines.append(_HEADER_CHANGED)
    if op == "drop":
        del lines[i]
    elif op == "dup":
        lines.insert(i, lines[i])
    elif op == "truncate":
        lines[i] = lines[i][: int(rng.integers(0, max(len(lines[i]), 1)))]
        del lines[i + 1:]
    elif op in ("cell", "delcell", "insert", "quote", "huge_int"):
        row = d if op in ("quote", "huge_int") else i
        sep = _sep(lines[row])
        cells = lines[row].split(sep)
        j = 0 if op == "huge_int" and rng.random() < 0.5 else int(rng.integers(0, len(cells)))
        if op == "cell":
            cells[j] = str(rng.choice(GARBAGE))
        elif op == "delcell":
            del cells[j]
        elif op == "insert":
            cells.insert(j, str(rng.choice(GARBAGE)))
        elif op == "quote":
            cells[j] = '"' + cells[j]
        else:
            cells[j] = str(rng.choice(HUGE_INTS))
        lines[row] = sep.join(cells)
    elif op == "swap_header" and h > 1:
        a = int(rng.integers(0, h - 1))
        lines[a], lines[a + 1] = lines[a + 1], lines[a]
    elif op == "dup_name":
        lines[:] = _duplicate_names(lines, h)
    elif op == "zero_rows":
        del lines[h:]
    elif op == "equal_times":
        lines[h:] = [_same_time(line) for line in lines[h:]]
    elif op == "wide_blank":  # a line of separators alone, up to 100,000 wide
        lines.insert(d, _sep(lines[d]) * int(rng.choice([10, 1000, 100_000])))
    elif op == "blank_stamp":  # a data row's first cells blank (a stamp, a frame number)
        sep = _sep(lines[d])
        cells = lines[d].split(sep)
        for j in range(min(len(cells), int(rng.integers(1, 4)))):
            cells[j] = ""
        lines[d] = sep.join(cells)
    return lines


_HEADER_CHANGED = "\x00header changed"


def _duplicate_names(lines: list[str], h: int) -> list[str]:
    """Every rigid body of the header renamed to the first one's name (Motive Name row, QTM BODY_NAMES,
    Vicon Segments names row); IDs stay, as when a user names two bodies alike."""
    out = list(lines)
    for k, line in enumerate(out[:h]):
        sep = _sep(line)
        cells = line.split(sep)
        above = out[k - 1].split(",") if k >= 1 else []
        if cells and cells[0] == "BODY_NAMES" and len(cells) > 2:
            out[k] = sep.join(cells[:1] + [cells[1]] * (len(cells) - 1))
            continue
        motive_names = len(cells) > 2 and (cells[1] == "Name" or (cells[1] == "" and len(above) > 2
                                                                   and above[1] == "" and "Rigid Body" in above))
        vicon_names = k >= 2 and out[k - 2].startswith("Segments")
        if motive_names or vicon_names:
            bodies = [j for j in range(2, len(cells)) if cells[j] and (vicon_names or above[j:j + 1] == ["Rigid Body"])]
            if bodies:
                first = cells[bodies[0]]
                out[k] = sep.join(first if j in bodies else c for j, c in enumerate(cells))
    return out


def _same_time(line: str) -> str:
    sep = _sep(line)
    cells = line.split(sep)
    if len(cells) > 2:
        cells[1 if sep != " " else 0] = "1.000000"
        if sep == " ":
            cells[0] = "1.0"
    return sep.join(cells)


def mutate(name: str, text: str, rng: np.random.Generator, n_bodies: int | None = None,
           ops: tuple[str, ...] | None = None) -> Case:
    """One to four mutations of ``text``, and command-line flags (units, up axis) drawn at random.
    ``n_bodies``: the rigid bodies the source's header declares, kept in the case while no mutation
    touched the header (renaming them alike does not count: both must stay). ``ops``: the mutations to
    apply (default: one to four drawn from :data:`OPS`)."""
    lines = text.splitlines()
    if ops is None:
        ops = tuple(str(rng.choice(OPS)) for _ in range(int(rng.integers(1, 5))))
    for op in ops:
        lines = _apply(op, lines, rng)
    changed = _HEADER_CHANGED in lines
    lines = [line for line in lines if line != _HEADER_CHANGED]
    args: tuple[str, ...] = ()
    r = rng.random()
    if r < 0.35:
        args = ("--units", str(rng.choice(["m", "cm", "mm", "auto"])))
    elif r < 0.45:
        args = ("--up", str(rng.choice(["y", "z"])))
    data, byte_ops = _encode(lines, rng)
    ops = ops + byte_ops
    bodies = None if changed or "utf16" in byte_ops else n_bodies
    return Case(name, data, args, ops, bodies)


def _encode(lines: list[str], rng: np.random.Generator) -> tuple[bytes, tuple[str, ...]]:
    """The lines as a file: LF or CRLF line ends, or (``mixed_eol``) LF, CRLF or a lone CR line by line;
    sometimes a UTF-8 byte-order mark, latin-1 or UTF-16."""
    ops = tuple(op for op, p in (("mixed_eol", 0.15), ("bom", 0.12), ("latin1", 0.05), ("utf16", 0.02))
                if rng.random() < p)
    if "mixed_eol" in ops:
        ends = rng.choice(["\n", "\r\n", "\r"], size=len(lines), p=[0.6, 0.25, 0.15])
        text = "".join(line + str(e) for line, e in zip(lines, ends))
    else:
        nl = "\r\n" if rng.random() < 0.3 else "\n"
        text = nl.join(lines) + (nl if lines else "")
    if "utf16" in ops:
        return text.encode("utf-16"), ops
    data = text.encode("latin-1", errors="replace") if "latin1" in ops else text.encode("utf-8")
    return (b"\xef\xbb\xbf" + data if "bom" in ops else data), ops


def check_output(out: Path) -> str:
    """'' when the canonical CSV is right in every way a reader can see; otherwise what is wrong."""
    head = out.read_text().split("\n", 1)[0]
    if head != "time,body,x,y,z,qx,qy,qz,qw":
        return f"header {head!r}"
    t = pd.read_csv(out, keep_default_na=False, na_values=[""], dtype={"body": str})
    if t.empty:
        return "no rows"
    if not np.all(np.isfinite(t.time.to_numpy(dtype=float))):
        return "a time that is not finite"
    pose = t[["x", "y", "z", "qx", "qy", "qz", "qw"]].to_numpy(dtype=float)
    blank = np.isnan(pose)
    if np.any(blank.any(axis=1) & ~blank.all(axis=1)):
        return "a row with part of a pose"
    full = ~blank.any(axis=1)
    if np.any(np.abs(pose[full, :3]) > 1e6):
        return "a position beyond 1e6 m"
    if np.any(np.abs(np.linalg.norm(pose[full, 3:], axis=1) - 1) > 1e-6):
        return "a quaternion that is not unit"
    for body, g in t.groupby("body", sort=False):
        if np.any(np.diff(g.time.to_numpy(dtype=float)) <= 0):
            return f"times of {body!r} do not increase"
    if np.any(np.diff(t.time.to_numpy(dtype=float)) < 0):
        return "rows not in time order"
    return ""


def judge(case: Case, tmp: Path, command: str = "convert") -> Verdict:
    """Run the case through the command line in this process."""
    src = tmp / case.name
    src.write_bytes(case.data)
    out = tmp / "out.csv"
    if out.exists():
        out.unlink()
    argv = [command, str(src)] + (["--out", str(out)] if command == "convert" else []) + list(case.args)
    err, std = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(record=True) as caught, contextlib.redirect_stderr(err), \
            contextlib.redirect_stdout(std):
        warnings.simplefilter("always")
        try:
            code = main(argv)
        except SystemExit as e:  # argparse
            code = e.code
        except Exception:  # noqa: BLE001 - every escape is a finding
            return Verdict(False, "traceback", traceback.format_exc(limit=-3).strip().splitlines()[-1])
    lines = [line for line in err.getvalue().splitlines() if line.strip()]
    if caught:
        return Verdict(False, "warning", f"{caught[0].category.__name__}: {caught[0].message}")
    left = [p.name for p in tmp.iterdir() if p.name.startswith(".out.csv")]
    if code == 2:
        if len(lines) != 1 or not lines[0].startswith("error: ") or str(src) not in lines[0]:
            return Verdict(False, "bad-error", " | ".join(lines)[:300])
        if out.exists() or left:
            return Verdict(False, "left-output", lines[0][:300])
        return Verdict(True, "exit2", lines[0][len("error: ") + len(str(src)):][:200])
    if code != 0:
        return Verdict(False, "bad-error", f"exit {code}: " + " | ".join(lines)[:300])
    if any(not line.startswith("warning: ") for line in lines):
        return Verdict(False, "bad-error", "exit 0 with stderr: " + " | ".join(lines)[:300])
    if command == "convert":
        problem = check_output(out)
        if not problem and case.bodies is not None:
            found = pd.read_csv(out, usecols=["body"], dtype=str, keep_default_na=False).body.nunique()
            problem = f"{found} bodies written, the header declares {case.bodies}" if found != case.bodies else ""
        if problem:
            return Verdict(False, "wrong-output", problem)
    return Verdict(True, "exit0")
