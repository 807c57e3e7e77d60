"""A report as a document: sections of paragraphs, bullet lists, tables and figures,
rendered as Markdown (report.md) or as one self-contained HTML page (report.html).

The reports (`report.py`, `sweep_report.py`) build a list of `Section`s once; both
files are renderings of that list, so a section added to a report appears in both.
The HTML page fetches nothing: its CSS is inline and its figures are PNGs embedded as
base64 data URIs (read from the folder the report is written to).
"""

from __future__ import annotations

import base64
import html
import re
from dataclasses import dataclass, field
from pathlib import Path

REPORT_HTML = "report.html"


@dataclass(frozen=True, kw_only=True)
class Table:
    """A table of text cells; `commands` (one per row, or None for a row without one)
    is a shell command that opens the row's subject, shown in the HTML only."""

    #: Column headings.
    columns: tuple[str, ...]
    #: Rows of cell text, each as long as `columns`.
    rows: tuple[tuple[str, ...], ...]
    #: Heading of the HTML column holding `commands`.
    command_column: str = ""
    #: Per row: a command to copy (e.g. open the trial in the web viewer), or None.
    commands: tuple[str | None, ...] = ()
    #: Colour percentage cells ("95.8 %") by their value in the HTML (a heat map).
    heat: bool = False

    def __post_init__(self) -> None:
        bad = [r for r in self.rows if len(r) != len(self.columns)]
        if bad:
            raise ValueError(f"table row {bad[0]!r} has {len(bad[0])} cells for {len(self.columns)} columns")
        if self.commands and len(self.commands) != len(self.rows):
            raise ValueError(f"{len(self.commands)} commands for {len(self.rows)} rows")


@dataclass(frozen=True)
class Figure:
    """A PNG in the report's folder, by file name."""

    #: File name, relative to the report's folder.
    file: str
    #: What it shows (Markdown alt text, HTML alt and caption).
    caption: str


@dataclass(frozen=True)
class Bullets:
    """A bullet list."""

    items: tuple[str, ...]


#: A block of a section: a paragraph (plain text; `code` in backticks), a list, a table or a figure.
Block = str | Bullets | Table | Figure


@dataclass(frozen=True)
class Section:
    """A heading (None: no heading, the blocks continue the previous section) and its blocks."""

    title: str | None
    blocks: tuple[Block, ...] = field(default_factory=tuple)
    #: Heading level: 1 for the report's title, 2 for its sections.
    level: int = 2


def to_markdown(sections: list[Section]) -> str:
    """The document as Markdown: one blank line between blocks, no trailing blank line."""
    parts: list[str] = []
    for section in sections:
        if section.title is not None:
            parts.append("#" * section.level + " " + section.title)
        for block in section.blocks:
            parts.append(_markdown_block(block))
    return "\n\n".join(parts) + "\n"


def _markdown_block(block: Block) -> str:
    if isinstance(block, str):
        return block
    if isinstance(block, Bullets):
        return "\n".join(f"- {item}" for item in block.items)
    if isinstance(block, Figure):
        return f"![{block.caption}]({block.file})"
    lines = ["| " + " | ".join(block.columns) + " |", "|---" * len(block.columns) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in block.rows]
    return "\n".join(lines)


_CSS = """
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", sans-serif; color: #1d2330; margin: 0;
       background: #f6f7f9; }
main { max-width: 1400px; margin: 0 auto; padding: 1.5em 2em 4em; background: #fff; min-height: 100vh; }
h1 { font-size: 1.6em; border-bottom: 3px solid #1f77b4; padding-bottom: .3em; }
h2 { font-size: 1.25em; margin-top: 2em; border-bottom: 1px solid #d7dbe2; padding-bottom: .2em; }
nav { font-size: .9em; margin: .5em 0 1.5em; }
nav a { margin-right: 1em; color: #1f77b4; text-decoration: none; white-space: nowrap; }
table { border-collapse: collapse; margin: .8em 0; font-size: .9em; font-variant-numeric: tabular-nums; }
th, td { border: 1px solid #d7dbe2; padding: .3em .6em; text-align: left; vertical-align: top; }
th { background: #eef1f5; font-weight: 600; }
tbody tr:nth-child(even) td:not(.heat) { background: #fafbfc; }
td.heat { text-align: right; }
code { font: .9em ui-monospace, "SFMono-Regular", Menlo, monospace; background: #eef1f5; padding: .1em .3em;
       border-radius: 3px; }
td code.command { user-select: all; font-size: .8em; }
td { min-width: 3em; }
figure { margin: 1em 0; }
figure img { max-width: min(100%, 560px); border: 1px solid #d7dbe2; }
figcaption { font-size: .9em; color: #5a6372; }
.scroll { overflow-x: auto; }
"""


def to_html(sections: list[Section], folder: Path) -> str:
    """The document as one HTML page; figures are read from `folder` and embedded."""
    title = next((s.title for s in sections if s.title is not None), "report")
    headed = [s for s in sections if s.title is not None and s.level == 2]
    out = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
           '<meta name="viewport" content="width=device-width, initial-scale=1">',
           f"<title>{html.escape(title)}</title>", f"<style>{_CSS}</style>", "</head>", "<body>", "<main>"]
    for section in sections:
        if section.title is not None:
            level = min(max(section.level, 1), 6)
            anchor = _anchor(section.title)
            out.append(f'<h{level} id="{anchor}">{html.escape(section.title)}</h{level}>')
            if level == 1 and len(headed) > 1:
                out.append("<nav>" + "".join(f'<a href="#{_anchor(s.title)}">{html.escape(s.title)}</a>'
                                             for s in headed) + "</nav>")
        for block in section.blocks:
            out.append(_html_block(block, folder))
    out += ["</main>", "</body>", "</html>"]
    return "\n".join(out) + "\n"


def write_html(sections: list[Section], folder: Path) -> Path:
    """Write `REPORT_HTML` into `folder` (where the figures are) and return its path."""
    path = Path(folder) / REPORT_HTML
    path.write_text(to_html(sections, Path(folder)), encoding="utf-8")
    return path


def _anchor(title: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-") or "section"


def _inline(text: str) -> str:
    """Escape text, with `code` spans and **bold** as in the Markdown."""
    pieces = re.split(r"(`[^`]*`)", text)
    out = []
    for piece in pieces:
        if len(piece) >= 2 and piece.startswith("`") and piece.endswith("`"):
            out.append(f"<code>{html.escape(piece[1:-1])}</code>")
        else:
            out.append(re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", html.escape(piece)))
    return "".join(out)


def _html_block(block: Block, folder: Path) -> str:
    if isinstance(block, str):
        return f"<p>{_inline(block)}</p>"
    if isinstance(block, Bullets):
        return "<ul>" + "".join(f"<li>{_inline(item)}</li>" for item in block.items) + "</ul>"
    if isinstance(block, Figure):
        return _html_figure(block, folder)
    columns = list(block.columns) + ([block.command_column] if block.commands else [])
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    rows = []
    for i, row in enumerate(block.rows):
        cells = "".join(_html_cell(cell, block.heat) for cell in row)
        if block.commands:
            command = block.commands[i]
            cells += (f'<td><code class="command">{html.escape(command)}</code></td>' if command
                      else "<td>not recorded</td>")
        rows.append(f"<tr>{cells}</tr>")
    return (f'<div class="scroll"><table><thead><tr>{head}</tr></thead><tbody>{"".join(rows)}</tbody>'
            "</table></div>")


_PERCENT = re.compile(r"^\s*(-?\d+(?:\.\d+)?)\s*%\s*$")


def _html_cell(text: str, heat: bool) -> str:
    match = _PERCENT.match(text) if heat else None
    if match is None:
        return f"<td>{_inline(text)}</td>"
    share = min(max(float(match.group(1)) / 100.0, 0.0), 1.0)
    # Red (0 %) through yellow to green (100 %), pale enough for dark text.
    hue = round(120 * share)
    return f'<td class="heat" style="background: hsl({hue}, 70%, 82%)">{html.escape(text)}</td>'


def _html_figure(figure: Figure, folder: Path) -> str:
    path = folder / figure.file
    caption = html.escape(figure.caption)
    if not path.is_file():
        return f"<figure><figcaption>{caption}: figure {html.escape(figure.file)} is missing</figcaption></figure>"
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (f'<figure><img src="data:image/png;base64,{data}" alt="{caption}">'
            f"<figcaption>{caption} ({html.escape(figure.file)})</figcaption></figure>")


__all__ = ["Bullets", "Figure", "REPORT_HTML", "Section", "Table", "to_html", "to_markdown", "write_html"]
