"""``rig report``: one self-contained HTML page with every table and figure of the evaluation.

It gathers the Markdown tables and PNG figures that the other commands wrote
(model card, sensor metrics and studies, comfort tables, tuning) and inlines
them: tables become HTML tables, figures become data URIs, so the page can be
mailed or archived as one file.
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Sequence
from pathlib import Path

from common.atomic_io import atomic_path

_CSS = """body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:0.9em;display:block;overflow-x:auto;max-width:100%}
td,th{border:1px solid #bbb;padding:3px 8px;
text-align:right}th{background:#eee}td:first-child,th:first-child{text-align:left}img{max-width:100%;
border:1px solid #ddd;margin:0.5em 0}h1{border-bottom:2px solid #444}h2{border-bottom:1px solid #aaa;
margin-top:2em}code{background:#f4f4f4;padding:1px 4px}pre{background:#f4f4f4;padding:6px;overflow-x:auto}
.summary{background:#f6f8fa;border:1px solid #ccd;padding:0.3em 1em}.summary h2{margin-top:0.4em}
.provenance{font-size:0.8em}
.provenance th{text-align:left;background:none;font-weight:500}.provenance td{text-align:left}"""


def _inline(text: str) -> str:
    t = html.escape(text)
    t = re.sub(r"`([^`]+)`", r"<code>\1</code>", t)
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", t)


def _special(line: str) -> bool:
    """A line that starts a block of its own (heading, table, list item, code fence)."""
    return line.startswith(("#", "|", "- ", "```"))


def markdown_to_html(md: str) -> str:
    """The Markdown subset the project writes: headings, tables, lists, code blocks, paragraphs.

    As in Markdown, consecutive lines are one paragraph and a list item continues on the lines after
    it until a blank line or the next item (the model cards wrap their lines at 100 characters).
    """
    out: list[str] = []
    lines = [ln.rstrip() for ln in md.splitlines()]
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("```"):
            j = i + 1
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            out.append("<pre>" + html.escape("\n".join(lines[i + 1:j])) + "</pre>")
            i = j + 1
            continue
        if line.startswith("#"):
            level = min(len(line) - len(line.lstrip("#")) + 1, 6)
            out.append(f"<h{level}>{_inline(line.lstrip('#').strip())}</h{level}>")
        elif line.startswith("|"):
            rows = []
            while i < len(lines) and lines[i].startswith("|"):
                cells = [c.strip() for c in lines[i].strip().strip("|").split("|")]
                if not all(re.fullmatch(r"-+:?|:?-+", c) for c in cells):
                    rows.append(cells)
                i += 1
            head, body = rows[0], rows[1:]
            out.append("<table><tr>" + "".join(f"<th>{_inline(c)}</th>" for c in head) + "</tr>"
                       + "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in body)
                       + "</table>")
            continue
        elif line.startswith("- "):
            items = []
            while i < len(lines) and lines[i].startswith("- "):
                text = [lines[i][2:]]
                i += 1
                while i < len(lines) and lines[i].strip() and not _special(lines[i].lstrip()):
                    text.append(lines[i].strip())
                    i += 1
                items.append(f"<li>{_inline(' '.join(text))}</li>")
            out.append("<ul>" + "".join(items) + "</ul>")
            continue
        elif line:
            text = [line]
            while i + 1 < len(lines) and lines[i + 1].strip() and not _special(lines[i + 1]):
                i += 1
                text.append(lines[i].strip())
            out.append(f"<p>{_inline(' '.join(text))}</p>")
        i += 1
    return "\n".join(out)


def image_tag(path: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    return f'<figure><img alt="{html.escape(path.name)}" src="data:image/png;base64,{data}"></figure>'


def figure_key(road_order: Sequence[str]):
    """Sort key of figure files: ``comfort_<road>_<kind>.png`` in ``road_order`` (time before PSD), the rest
    by name after them, so figures follow the tables' road order."""
    def key(path: Path) -> tuple:
        m = re.fullmatch(r"comfort_(.+)_(time|psd)\.png", path.name)
        if m and m.group(1) in road_order:
            return (0, road_order.index(m.group(1)), m.group(2) != "time", path.name)
        return (1, 0, False, path.name)
    return key


def build_report(sections: Sequence[tuple], out_path: Path, title: str, preface: str = "",
                 key=None, drop_text: str = "") -> Path:
    """Each section: a title, a folder and optionally a figure pattern (default ``*.png``); the folder's
    *.md files and matching figures are inlined, figures in ``key`` order. ``preface`` (HTML) comes first
    (the summary and the provenance); ``drop_text``, the summary's Markdown, is left out of the sections
    that would repeat it."""
    body = [f"<h1>{html.escape(title)}</h1>", preface]
    for name, folder, *pattern in sections:
        if folder is None or not folder.is_dir():
            continue
        body.append(f"<h2>{html.escape(name)}</h2>")
        for md in sorted(folder.glob("*.md")):
            text = md.read_text()
            body.append(markdown_to_html(text.replace(drop_text, "") if drop_text else text))
        for png in sorted(folder.glob(pattern[0] if pattern else "*.png"), key=key):
            body.append(image_tag(png))
    page = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{_CSS}</style></head><body>{''.join(body)}</body></html>")
    with atomic_path(out_path) as tmp:
        tmp.write_text(page)
    return out_path
