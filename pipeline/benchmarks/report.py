"""Tables and plot of the benchmark in the paper's layout, with the paper's published numbers beside ours.

The paper's Tables 1-2 report, per task, the success count out of 50 trials of 3 minutes and the planning
time of four planners: (1) CBiRRT, (2) CBiRRT with bridge-test sampling, (3) CBiRRT with the guiding
constraints, (4) CBiRRT with the guiding and the pose constraints (the method). Section 5.3 gives planner
4's times on the three transfer tasks. The numbers are in ``data/published_results.json`` (transcribed
from the paper); planners 1 and 2 also had a separate 30-minute run of 10 trials per setup, which solved
one trial (remove_nut, planner 1, 685 s).
"""
from __future__ import annotations

import html
import io
from pathlib import Path

import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 - after choosing the headless backend
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from mocap_io.atomic import atomic_write_bytes, atomic_write_text
from pipeline.benchmarks.planning import breakdown, breakdown_markdown
from pipeline.outputs.html import page, table

__all__ = ["summary_frame", "table1", "table2", "transfer_table", "robots_table", "plot_times", "write_reports",
           "PAPER_TASKS", "TRANSFER_TASKS", "PAPER_TRANSFER_S"]

PAPER_TASKS = ("unhang_tire", "hang_tire", "remove_nut", "insert_nut", "retrieve_cup")
TRANSFER_TASKS = ("remove_nut_obstacle", "insert_nut_lower_right", "retrieve_cup_obstacle")
#: the paper's Tables 1-2 and Section 5.3 (transcribed from the paper)
PUBLISHED = json.loads((Path(__file__).parent / "data" / "published_results.json").read_text())
#: Section 5.3: mean +- std planning time of the method on the transfer tasks
PAPER_TRANSFER_S = {t: tuple(d["time_s"]) for t, d in PUBLISHED["section_5_3_transfer_planner4"].items()}
COLUMNS = (("cbirrt", "(1) CBiRRT"), ("cbirrt-bridge", "(2) bridge test"), ("cbirrt-guiding", "(3) guiding"),
           ("cbirrt-guiding-pose", "(4) guiding + pose"), ("ompl-rrtconnect", "OMPL RRTConnect"))
#: our methods' numbers in the paper's tables
PAPER_PLANNER = {"cbirrt": "1", "cbirrt-bridge": "2", "cbirrt-guiding": "3", "cbirrt-guiding-pose": "4"}


def paper_success(task: str, method: str) -> str:
    """The paper's Table 1 cell (50 trials of 3 min), "N/A", or "not in the paper"."""
    k = PAPER_PLANNER.get(method)
    if k is None:
        return "not in the paper"
    cell = PUBLISHED["table1_success"][k].get(task)
    if cell is None and method == "cbirrt-guiding-pose" and task in PAPER_TRANSFER_S:
        cell = PUBLISHED["section_5_3_transfer_planner4"][task]["success"]
    return "not in the paper" if cell is None else cell


def paper_time(task: str, method: str) -> tuple | None:
    """The paper's (mean, std) planning time in s (Table 2, Section 5.3), or None."""
    k = PAPER_PLANNER.get(method)
    if k is None:
        return None
    t = PUBLISHED["table2_time_s"].get(k, {}).get(task)
    if t is None and k == "4":
        t = PAPER_TRANSFER_S.get(task)
    return None if t is None else tuple(t)


CUP_TASKS = ("retrieve_cup", "retrieve_cup_obstacle")


PAPER_ROBOT = "pr2"


def _with_robot(df: pd.DataFrame) -> pd.DataFrame:
    if "robot" not in df:
        df = df.assign(robot=PAPER_ROBOT)
    return df.assign(robot=df["robot"].fillna(PAPER_ROBOT))


def summary_frame(df: pd.DataFrame) -> pd.DataFrame:
    """Per (robot, task, method): trials, successes, not-applicable count, errors, timeout, and the planning
    time of the successful trials (mean, std, median, max)."""
    if df.empty:
        return pd.DataFrame()
    df = _with_robot(df)
    rows = []
    for (r, t, m), g in df.groupby(["robot", "task", "method"], sort=False):
        ok = g[g["status"] == "success"]["time_s"].astype(float).to_numpy()
        rows.append({"robot": r, "task": t, "method": m, "n": len(g), "success": int((g["status"] == "success").sum()),
                     "not_applicable": int((g["status"] == "not_applicable").sum()),
                     "errors": int((g["status"] == "error").sum()),
                     "timeout_s": float(g["timeout_s"].max()) if "timeout_s" in g else float("nan"),
                     "mean_s": float(ok.mean()) if len(ok) else np.nan,
                     "std_s": float(ok.std(ddof=1)) if len(ok) > 1 else (0.0 if len(ok) else np.nan),
                     "median_s": float(np.median(ok)) if len(ok) else np.nan,
                     "max_s": float(ok.max()) if len(ok) else np.nan})
    return pd.DataFrame(rows)


def _cell(s: pd.DataFrame, task: str, method: str, fmt) -> str:
    r = s[(s["task"] == task) & (s["method"] == method)]
    if r.empty:
        return "N/A" if (task in CUP_TASKS and method not in ("cbirrt-guiding-pose",)) else "not run"
    r = r.iloc[0]
    if r["not_applicable"] == r["n"]:
        return "N/A"
    return fmt(r)


def _methods_present(s: pd.DataFrame) -> list:
    have = set(s["method"]) if len(s) else set()
    return [(m, label) for m, label in COLUMNS if m in have]


def table1(s: pd.DataFrame, tasks=PAPER_TASKS) -> str:
    """Success counts per task (rows) and planner (columns): ours, then the paper's."""
    cols = _methods_present(s)
    head = "| task | " + " | ".join(f"{label}: ours | paper" for _, label in cols) + " |"
    lines = [head, "|---|" + "---|---|" * len(cols)]
    for t in tasks:
        cells = []
        for m, _ in cols:
            ours = _cell(s, t, m, lambda r: f"{r['success']}/{r['n']} ({r['timeout_s']:.0f} s)")
            paper = paper_success(t, m)
            cells += [ours, paper]
        lines.append(f"| {t} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def table2(s: pd.DataFrame, tasks=PAPER_TASKS) -> str:
    """Planning time of the successful trials, per task and planner: ours (mean +- std, median) and the
    paper's (mean +- std), and for planner 4 how many times faster ours is (the paper's mean over ours)."""
    cols = _methods_present(s)
    lines = ["| task | " + " | ".join(f"{label}: ours | paper" for _, label in cols) + " | (4): ours vs paper |",
             "|---|" + "---|---|" * len(cols) + "---|"]

    def fmt(r):
        if r["success"] == 0:
            return f"none solved (0/{r['n']})"
        return f"{r['mean_s']:.2f} +- {r['std_s']:.2f} s (median {r['median_s']:.2f})"

    for t in tasks:
        cells = []
        for m, _ in cols:
            p = paper_time(t, m)
            cells += [_cell(s, t, m, fmt), "" if p is None else f"{p[0]:.3g} +- {p[1]:.3g} s"]
        lines.append(f"| {t} | " + " | ".join(cells) + f" | {_speedup(s, t)} |")
    return "\n".join(lines) + "\n"


def _speedup(s: pd.DataFrame, task: str) -> str:
    """"Nx faster" (or slower) of planner 4's mean time against the paper's."""
    r = s[(s["task"] == task) & (s["method"] == "cbirrt-guiding-pose")]
    p = paper_time(task, "cbirrt-guiding-pose")
    if r.empty or p is None or r.iloc[0]["success"] == 0:
        return ""
    x = p[0] / r.iloc[0]["mean_s"]
    return f"{x:.1f}x faster" if x >= 1 else f"{1 / x:.1f}x slower"


def robots_table(s: pd.DataFrame, method: str = "cbirrt-guiding-pose") -> str:
    """The method on every task, one column per robot: success count and median (mean) planning time."""
    robots = sorted(set(s["robot"]), key=lambda r: (r != PAPER_ROBOT, r)) if len(s) else []
    lines = ["| task | " + " | ".join(f"{r}: solved | {r}: median (mean) s" for r in robots) + " |",
             "|---|" + "---|---|" * len(robots)]
    for t in PAPER_TASKS + TRANSFER_TASKS + tuple(sorted(set(s["task"]) - set(PAPER_TASKS + TRANSFER_TASKS)) if len(s) else ()):
        cells = []
        for r in robots:
            g = s[(s["robot"] == r) & (s["task"] == t) & (s["method"] == method)]
            if g.empty:
                cells += ["not run", ""]
                continue
            g = g.iloc[0]
            cells += [f"{g['success']}/{g['n']}", "-" if g["success"] == 0 else f"{g['median_s']:.2f} ({g['mean_s']:.2f})"]
        if any(c != "not run" for c in cells[::2]):
            lines.append(f"| {t} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def transfer_table(s: pd.DataFrame) -> str:
    """Section 5.3: the method on the three transfer tasks, with the paper's times."""
    lines = ["| task | success (ours) | time, ours: mean +- std (median) | time (paper) | ours vs paper |",
             "|---|---|---|---|---|"]
    for t in TRANSFER_TASKS:
        r = s[(s["task"] == t) & (s["method"] == "cbirrt-guiding-pose")]
        mean, std = PAPER_TRANSFER_S[t]
        if r.empty:
            lines.append(f"| {t} | not run | | {mean:.2f} +- {std:.2f} s | |")
            continue
        r = r.iloc[0]
        tm = "-" if r["success"] == 0 else f"{r['mean_s']:.2f} +- {r['std_s']:.2f} s ({r['median_s']:.2f})"
        lines.append(f"| {t} | {r['success']}/{r['n']} | {tm} | {mean:.2f} +- {std:.2f} s | {_speedup(s, t)} |")
    return "\n".join(lines) + "\n"


def plot_times(df: pd.DataFrame, path: Path) -> Path:
    """Planning-time distributions per task and method (log scale): the successful trials as points, the
    failures as crosses at their timeout."""
    tasks = [t for t in PAPER_TASKS + TRANSFER_TASKS if t in set(df["task"])]
    methods = [m for m, _ in COLUMNS if m in set(df["method"])]
    fig, ax = plt.subplots(figsize=(max(8, 1.4 * len(tasks)), 4.8))
    width = 0.8 / max(len(methods), 1)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    rng = np.random.default_rng(0)  # jitter only
    for j, m in enumerate(methods):
        for i, t in enumerate(tasks):
            g = df[(df["task"] == t) & (df["method"] == m)]
            if g.empty or (g["status"] == "not_applicable").all():
                continue
            x = i - 0.4 + width * (j + 0.5)
            ok = g[g["status"] == "success"]["time_s"].astype(float).to_numpy()
            bad = g[g["status"] != "success"]
            if len(ok):
                ax.scatter(x + rng.uniform(-width / 4, width / 4, len(ok)), ok, s=8, color=colors[j % 10], alpha=0.7,
                           label=m)
                ax.plot([x - width / 3, x + width / 3], [np.median(ok)] * 2, color="k", lw=1.5)
            if len(bad):
                tb = bad["timeout_s"].astype(float).to_numpy() if "timeout_s" in bad else bad["time_s"].astype(float).to_numpy()
                ax.scatter(x + rng.uniform(-width / 4, width / 4, len(bad)), tb, marker="x", s=14, color=colors[j % 10],
                           label=m)
    handles, labels = ax.get_legend_handles_labels()
    uniq: dict = {}
    for lab, h in zip(labels, handles):  # the first artist of each method (a dot where it solved any)
        uniq.setdefault(lab, h)
    ax.legend(uniq.values(), uniq.keys(), fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # beside the plot: the timeouts sit at the top
    ax.set_yscale("log")
    ax.set_xticks(range(len(tasks)))
    ax.set_xticklabels([t.replace("_", "\n") for t in tasks], fontsize=8)
    ax.set_ylabel("planning time (s); x = failed at its timeout")
    ax.set_title("planning time per task and method (points: solved trials, bar: median)")
    ax.grid(True, axis="y", which="both", alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(Path(path), buf.getvalue())
    return Path(path)


def _provenance(df: pd.DataFrame) -> str:
    parts = []
    for col in ("commit", "version", "machine"):
        if col in df:
            vals = sorted({str(v) for v in df[col].dropna()})
            parts.append(f"{col}: {', '.join(vals) if vals else '-'}")
    parts.append(f"trials: {len(df)}; seeds {int(df['seed'].min())}-{int(df['seed'].max())}")
    if "cpu_steal" in df and df["cpu_steal"].notna().any():
        parts.append(f"CPU steal by the VM's host during the trials: median {df['cpu_steal'].median():.0%} "
                     f"(times inflate by about 1 / (1 - steal))")
    return "; ".join(parts)


def write_reports(df: pd.DataFrame, out_dir: Path, label: str = "") -> dict:
    """``table1.md``, ``table2.md``, ``transfer.md``, ``summary.csv``, ``breakdown.md`` (where planning time
    goes) and ``times.png`` in ``out_dir``."""
    out_dir = Path(out_dir)
    df = _with_robot(df) if len(df) else df
    s_all = summary_frame(df)
    s = s_all[s_all["robot"] == PAPER_ROBOT] if len(s_all) else s_all  # the paper's tables: its robot
    paper_df = df[df["robot"] == PAPER_ROBOT] if len(df) else df
    prov = _provenance(paper_df if len(paper_df) else df)
    note = f"\n{label}\n" if label else ""
    files = {
        "table1": atomic_write_text(out_dir / "table1.md", "# Table 1: success count per task and planner\n\n"
                                    "Ours: solved and validated trials out of those run (timeout per trial). "
                                    "Paper: its Table 1 (50 trials of 3 min each; planners 1 and 2 also ran 10 trials "
                                    "of 30 min per setup and solved one, remove_nut with planner 1 in 685 s).\n" + note + "\n" + table1(s) + f"\n{prov}\n"),
        "table2": atomic_write_text(out_dir / "table2.md", "# Table 2: planning time of the solved trials\n\n"
                                    "Mean +- std (median) over the solved trials only; the paper's mean +- std beside ours.\n" + note + "\n" + table2(s) +
                                    f"\n{prov}\n"),
        "transfer": atomic_write_text(out_dir / "transfer.md", "# Section 5.3: transfer tasks\n\n" + note + "\n" +
                                      transfer_table(s) + f"\n{prov}\n"),
        "summary": atomic_write_text(out_dir / "summary.csv", s_all.to_csv(index=False)),
        "robots": atomic_write_text(out_dir / "robots.md", "# The method on every robot\n\n"
                                    "The same learned constraints (one learned.json per task) planned for each "
                                    "robot; solved and validated trials, median (mean) planning time.\n" + note + "\n"
                                    + robots_table(s_all) + f"\n{_provenance(df)}\n"),
        "breakdown": atomic_write_text(out_dir / "breakdown.md", "# Where planning time goes\n\n"
                                       "Shares of the solved trials' planning time, per robot; the raw cost of one "
                                       "collision check is measured beside each trial.\n" + note + "\n"
                                       + breakdown_markdown(breakdown(df)) + f"\n{prov}\n"),
    }
    files["times"] = plot_times(paper_df, out_dir / "times.png")
    files["page"] = write_page(out_dir, [files[k] for k in ("table1", "table2", "transfer", "robots", "breakdown")],
                               "times.png")
    return {k: str(v) for k, v in files.items()}


def _md_to_html(md: str) -> str:
    """The tables' markdown as HTML: headings, paragraphs and pipe tables (all this module writes)."""
    out, rows = [], []

    def flush():
        if rows:
            head, body = rows[0], [r for r in rows[1:] if not set("".join(r)) <= set("-: ")]
            out.append(table(body, head))
            rows.clear()

    for line in md.splitlines():
        if line.startswith("|"):
            rows.append([c.strip() for c in line.strip().strip("|").split("|")])
            continue
        flush()
        if line.startswith("# "):
            out.append(f"<h2>{html.escape(line[2:])}</h2>")
        elif line.strip():
            out.append(f"<p>{html.escape(line)}</p>")
    flush()
    return "\n".join(out)


def write_page(out_dir: Path, tables: list, plot: str) -> Path:
    """``report.html``: the tables and the plot on one page that opens from the file system."""
    body = "\n".join(_md_to_html(Path(t).read_text()) for t in tables)
    body = f'<h1>Planning benchmark</h1><img alt="planning times" src="{html.escape(plot)}">\n{body}'
    return atomic_write_text(Path(out_dir) / "report.html", page("Planning benchmark", body))
