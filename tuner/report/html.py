"""Writer of the report page ``DIR/report/index.html``: one self-contained HTML file.

The figures are embedded as base64 PNG data URIs and the style sheet is inline, so
the page opens from disk with no network and nothing fetched; no script runs.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from dataclasses import dataclass, field

__all__ = ["PageFigure", "PageSection", "report_html"]

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 84rem; margin: 1.5rem auto; padding: 0 1rem;
       color: #1a1a1a; line-height: 1.45; }
h1 { font-size: 1.5rem; } h2 { font-size: 1.2rem; border-bottom: 1px solid #ccc; margin-top: 2rem; }
figure { margin: 1rem 0; } figure img { max-width: min(100%, 64rem); height: auto; border: 1px solid #ddd; }
figcaption { font-size: 0.9rem; color: #333; }
code { background: #f3f3f3; padding: 0 0.2rem; font-size: 0.85rem; }
div.wide { overflow-x: auto; } table { border-collapse: collapse; font-size: 0.8rem; margin: 0.5rem 0; }
th, td { border: 1px solid #ccc; padding: 0.15rem 0.4rem; text-align: right; }
th { background: #f0f0f0; } td.text, th.text { text-align: left; }
td.fail { background: #f4a582; font-weight: bold; } td.near { background: #fee08b; }
p.note { background: #f7f7f7; border-left: 3px solid #999; padding: 0.4rem 0.8rem; }
.verdict-pass { color: #1a7a1a; font-weight: bold; } .verdict-fail { color: #b2182b; font-weight: bold; }
table.summary { font-size: 1rem; margin: 0.5rem 0 1rem; } table.summary th, table.summary td { text-align: left; }
table.summary tr.verdict-fail td { background: #fde0dc; }
"""


@dataclass(frozen=True)
class PageFigure:
    """A figure of the page: its file name, PNG bytes, caption and the command that redraws it."""

    name: str
    png: bytes
    caption: str
    command: str


@dataclass(frozen=True)
class PageSection:
    """A numbered section: a title, paragraphs (HTML-escaped text), figures, and tables
    (``(caption, header, rows)``; a cell is text or ``(text, css class)``)."""

    title: str
    paragraphs: tuple[str, ...] = ()
    figures: tuple[PageFigure, ...] = ()
    tables: tuple[tuple[str, tuple[str, ...], tuple[tuple[object, ...], ...]], ...] = ()
    notes: tuple[str, ...] = field(default=())


def _cell(tag: str, cell: object) -> str:
    text, css = cell if isinstance(cell, tuple) else (cell, "")
    attribute = f' class="{css}"' if css else ""
    return f"<{tag}{attribute}>{html.escape(str(text))}</{tag}>"


def _table(caption: str, header: tuple[str, ...], rows: tuple[tuple[object, ...], ...]) -> str:
    lines = [
        f'<div class="wide"><table><caption>{html.escape(caption)}</caption>',
        "<tr>" + "".join(_cell("th", h) for h in header) + "</tr>",
    ]
    lines += ["<tr>" + "".join(_cell("td", cell) for cell in row) + "</tr>" for row in rows]
    return "\n".join([*lines, "</table></div>"])


def _figure(figure: PageFigure) -> str:
    data = base64.b64encode(figure.png).decode("ascii")
    return (
        f'<figure id="{html.escape(figure.name)}"><img alt="{html.escape(figure.caption)}" '
        f'src="data:image/png;base64,{data}">'
        f"<figcaption>{html.escape(figure.caption)} File <code>{html.escape(figure.name)}.png</code>; "
        f"redraw: <code>{html.escape(figure.command)}</code></figcaption></figure>"
    )


def _summary(rows: Sequence) -> str:
    """The opening summary (:class:`tuner.report.summary.SummaryRow` each): one row per
    verdict, green where it is good news and red where it is not."""
    lines = ['<table id="summary" class="summary">']
    for row in rows:
        css = "verdict-pass" if row.good else "verdict-fail"
        text = html.escape(row.text)
        if row.link is not None:
            target, shown = row.link
            text += f' <a href="{html.escape(target)}">{html.escape(shown)}</a>'
        lines.append(f'<tr class="{css}"><th>{html.escape(row.label)}</th><td>{text}</td></tr>')
    return "\n".join([*lines, "</table>"])


def report_html(title: str, verdict: str, passed: bool, sections: list[PageSection], summary: Sequence = ()) -> str:
    """The whole page: a title, the summary of the verdicts, the grid's verdict, then each
    section in order."""
    css = "verdict-pass" if passed else "verdict-fail"
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        *([_summary(summary)] if summary else []),
        f'<p class="{css}">{html.escape(verdict)}</p>',
    ]
    for number, section in enumerate(sections, start=1):
        parts.append(f"<h2>{number}. {html.escape(section.title)}</h2>")
        parts += [f"<p>{html.escape(text)}</p>" for text in section.paragraphs]
        parts += [f'<p class="note">{html.escape(text)}</p>' for text in section.notes]
        parts += [_figure(figure) for figure in section.figures]
        parts += [_table(*table) for table in section.tables]
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
