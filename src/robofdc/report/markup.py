"""The HTML building blocks of the report's sections: escaping, number formats, tables."""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from typing import Any

__all__ = ["escape", "num", "pct", "table", "td"]


def escape(x: Any) -> str:
    """``str(x)`` escaped for HTML text and attribute values."""
    return html.escape(str(x), quote=True)


def pct(frac: float | None) -> str:
    """A fraction as a percentage with one decimal; ``-`` for None or NaN."""
    if frac is None or (isinstance(frac, float) and not math.isfinite(frac)):
        return "-"
    return f"{100.0 * frac:.1f}"


def num(x: float | None, fmt: str = ".3g") -> str:
    """A number in format ``fmt``; ``-`` for None or NaN."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return format(x, fmt)


def table(head: Sequence[str], rows: Sequence[Sequence[str]], head_cls: Sequence[str] = ()
          ) -> str:
    """An HTML table; cells are given as already-built ``<td ...>...</td>`` strings."""
    hc = list(head_cls) + [""] * (len(head) - len(head_cls))
    th = "".join(f'<th class="{c}">{h}</th>' for h, c in zip(head, hc))
    body = "".join("<tr>" + "".join(r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>"


def td(text: str, cls: str = "") -> str:
    """One table cell of already-escaped ``text``, with an optional CSS class."""
    return f'<td class="{cls}">{text}</td>' if cls else f"<td>{text}</td>"
