"""The project's one HTML writer: pages that open from the file system, with no server and no internet
(inline styles, relative links), for a run's ``report.html`` and the planning benchmark's."""
from __future__ import annotations

import html

import numpy as np

__all__ = ["CSS", "escape", "number", "table", "Raw", "page"]

CSS = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 70em; color: #222; padding: 0 1em; }
h1 { margin-bottom: 0.2em; } h2 { margin-top: 1.6em; border-bottom: 1px solid #ddd; }
.ok { color: #17803d; font-weight: bold; } .bad { color: #b3261e; font-weight: bold; }
table { border-collapse: collapse; margin: 0.6em 0; } td, th { border: 1px solid #ccc; padding: 0.25em 0.6em; }
th { background: #f3f3f3; text-align: left; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
img, video { max-width: 100%; border: 1px solid #ccc; } .row { display: flex; gap: 1em; flex-wrap: wrap; }
.row > div { flex: 1 1 30em; } code { background: #f3f3f3; padding: 0 0.2em; }
"""


def escape(x) -> str:
    """``x`` as HTML text."""
    return html.escape(str(x))


def number(x, fmt: str = "{:.3g}") -> str:
    """A table cell's number: integers with thousands separators, floats by ``fmt``, infinities as signs."""
    if x is None:
        return ""
    if isinstance(x, float) and not np.isfinite(x):
        return "&infin;" if x > 0 else "&minus;&infin;"
    if isinstance(x, (int, np.integer)) and not isinstance(x, bool):
        return f"{int(x):,}"
    return fmt.format(x) if isinstance(x, (float, np.floating)) else escape(x)


def table(rows, header=None) -> str:
    """An HTML table of ``rows`` (numbers right-aligned, text escaped unless it is :class:`Raw`)."""
    out = ["<table>"]
    if header:
        out.append("<tr>" + "".join(f"<th>{escape(h)}</th>" for h in header) + "</tr>")
    for r in rows:
        cells = []
        for c in r:
            is_num = isinstance(c, (int, float)) and not isinstance(c, bool)
            text = c if isinstance(c, Raw) else escape(c)
            cells.append(f'<td class="num">{number(c)}</td>' if is_num else f"<td>{text}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    return "\n".join(out + ["</table>"])


class Raw(str):
    """Already-escaped HTML for a table cell."""


def page(title: str, body: str, css: str = CSS) -> str:
    """A whole HTML5 page: ``title`` (escaped here), ``body`` (HTML), the styles inline."""
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{escape(title)}</title>'
            f"<style>{css}</style></head><body>\n{body}\n</body></html>\n")
