"""Short text and HTML views of synth's results (``repr`` and Jupyter's ``_repr_html_``).

Plain Python: the results' own classes call these, so a notebook shows a small table of a
certificate or a synthesis instead of a dataclass dump of several hundred characters.
"""
from __future__ import annotations

import html
import math


def fmt(v, digits: int = 6) -> str:
    """A number for a table: ``g`` format, inf as "inf", None/NaN as "-"."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return str(v)


def html_table(title: str, header: list[str], rows: list[list]) -> str:
    """A small HTML table (escaped) with a caption."""
    esc = html.escape
    head = "".join(f"<th>{esc(str(h))}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{esc(fmt(c))}</td>" for c in r) + "</tr>" for r in rows)
    return (f"<table><caption style='text-align:left'><b>{esc(title)}</b></caption>"
            f"<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")
