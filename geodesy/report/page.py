"""The building blocks of a self-contained HTML report page (no remote resource)."""

from __future__ import annotations

import base64
import html
from collections.abc import Iterable

CHECK_SCRIPT = """<script>
window.__errors = [];
window.addEventListener("error", e => window.__errors.push(String(e.message || e)), true);
window.addEventListener("load", () => {
  const imgs = Array.from(document.images);
  const bad = imgs.filter(i => !(i.complete && i.naturalWidth > 0)).length;
  document.body.dataset.check = (bad || window.__errors.length)
    ? `error: ${bad} broken images; ${window.__errors.join("; ")}` : `ok: ${imgs.length} images`;
});
</script>"""
"""Records on load whether every image decoded and whether a script error occurred, in
``body[data-check]`` (read by tools/screenshot_report.py and the report tests)."""

CSS = """body{font-family:sans-serif;margin:2em auto;max-width:980px;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:0.9em}td,th{border:1px solid #ccc;
padding:0.25em 0.6em;text-align:right}th{background:#eee}td:first-child{text-align:left}
img{max-width:100%;display:block;margin:1em 0}code{font-size:0.85em}"""


def img(png: bytes, alt: str) -> str:
    """An ``<img>`` with the PNG embedded as a data URI."""
    data = base64.b64encode(png).decode()
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'


def table(head: list[str], rows: list[list[str]]) -> str:
    """An HTML table; every cell is escaped."""
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows
    )
    return f"<table><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>"


def items(tag: str, texts: Iterable[str]) -> str:
    """An ``<ol>`` or ``<ul>`` of escaped texts."""
    return f"<{tag}>" + "".join(f"<li>{html.escape(t)}</li>" for t in texts) + f"</{tag}>"


def document(title: str, body: Iterable[str]) -> str:
    """The whole page: head, ``<h1>`` title, the body parts, the check script."""
    return "\n".join(
        [
            "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
            f"<title>{html.escape(title)}</title>",
            f"<style>{CSS}</style></head><body>",
            f"<h1>{html.escape(title)}</h1>",
            *body,
            CHECK_SCRIPT,
            "</body></html>",
        ]
    )
