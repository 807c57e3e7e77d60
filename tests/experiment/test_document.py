"""A report as sections, rendered as Markdown and HTML (handover_sim/experiment/document.py)."""

from __future__ import annotations

import base64

import pytest

from handover_sim.experiment.document import Bullets, Figure, Section, Table, to_html, to_markdown, write_html

PNG = base64.b64decode("iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8DwHwAFBQIAX8jx0gAAAABJRU5ErkJggg==")


def _document() -> list[Section]:
    return [Section("A <report>", ("3 trials",), level=1),
            Section(None, (Table(columns=("method", "success"), rows=(("a", "95.8 %"), ("b", "0.0 %")), heat=True),
                           Figure("chart.png", "the chart"))),
            Section("Failed trials", ("Open one: `view RUN --web`.", Bullets(("x > y", "**z**")),
                                      Table(columns=("trial",), rows=(("P01/mug/a",), ("P02/mug/a",)),
                                            command_column="open", commands=("view R --web --trial P01/mug/a", None))))]


def test_markdown_blocks_one_blank_line_apart():
    assert to_markdown(_document()) == (
        "# A <report>\n\n3 trials\n\n| method | success |\n|---|---|\n| a | 95.8 % |\n| b | 0.0 % |\n\n"
        "![the chart](chart.png)\n\n## Failed trials\n\nOpen one: `view RUN --web`.\n\n- x > y\n- **z**\n\n"
        "| trial |\n|---|\n| P01/mug/a |\n| P02/mug/a |\n")


def test_html_escapes_embeds_and_adds_the_commands(tmp_path):
    (tmp_path / "chart.png").write_bytes(PNG)
    page = write_html(_document(), tmp_path).read_text()
    assert "<title>A &lt;report&gt;</title>" in page and '<h1 id="a-report">A &lt;report&gt;</h1>' in page
    assert f'src="data:image/png;base64,{base64.b64encode(PNG).decode()}"' in page
    assert "<li>x &gt; y</li><li><strong>z</strong></li>" in page and "<code>view RUN --web</code>" in page
    assert '<code class="command">view R --web --trial P01/mug/a</code>' in page and "<td>not recorded</td>" in page
    assert "<th>open</th>" in page and page.count("<th>") == 4  # the command column only where commands are
    # heat cells: green at 100 %, red at 0 %
    assert 'style="background: hsl(115, 70%, 82%)">95.8 %</td>' in page
    assert 'style="background: hsl(0, 70%, 82%)">0.0 %</td>' in page


def test_a_missing_figure_is_said_not_fetched(tmp_path):
    page = to_html(_document(), tmp_path)
    assert "figure chart.png is missing" in page and "<img" not in page


def test_rows_and_commands_must_fit_the_columns():
    with pytest.raises(ValueError, match="2 cells for 1 columns"):
        Table(columns=("a",), rows=(("1", "2"),))
    with pytest.raises(ValueError, match="1 commands for 2 rows"):
        Table(columns=("a",), rows=(("1",), ("2",)), commands=("x",))
