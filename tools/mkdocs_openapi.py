"""MkDocs hook (``mkdocs.yml``): the HTTP reference page (``docs/http-api.md``) from the
service's own OpenAPI document, built in-process (no server): every operation with its
summary, parameters, request body and success responses, so the page cannot drift from
the code."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

MARKER = "<!-- openapi -->"
PARAMETERS = "| parameter | in | type | required | description |\n|---|---|---|---|---|"


def _type(schema: dict[str, Any]) -> str:
    if "$ref" in schema:
        return f"`{schema['$ref'].rsplit('/', 1)[-1]}`"
    if schema.get("type") == "array" and "items" in schema:
        return f"array of {_type(schema['items'])}"
    return f"`{schema.get('type', 'object')}`"


def _cell(text: object) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _parameter(p: dict[str, Any]) -> str:
    required = "yes" if p.get("required") else "no"
    kind, what = _type(p.get("schema", {})), _cell(p.get("description", ""))
    return f"| `{p['name']}` | {p['in']} | {kind} | {required} | {what} |"


def _operation(method: str, path: str, op: dict[str, Any]) -> list[str]:
    out = [f"## `{method.upper()} {path}`\n\n{_cell(op.get('summary', ''))}\n"]
    if params := op.get("parameters", []):
        out += [PARAMETERS, *map(_parameter, params), ""]
    if body := op.get("requestBody", {}).get("content", {}):
        kinds = ", ".join(f"{k} ({_type(v.get('schema', {}))})" for k, v in body.items())
        out.append(f"Request body: {kinds}\n")
    answers = ", ".join(
        f"`{code}` {_cell(r.get('description', ''))}"
        for code, r in op["responses"].items()
        if code.startswith(("1", "2", "3"))
    )
    out.append(f"Responses: {answers}; errors are problem documents (RFC 9457).\n")
    return out


def operations_markdown(spec: dict[str, Any]) -> str:
    """Markdown of every operation of ``spec`` (an OpenAPI document), in its order."""
    return "\n".join(
        line
        for path, methods in spec["paths"].items()
        for method, op in methods.items()
        for line in _operation(method, path, op)
    )


def on_page_markdown(markdown: str, page: Any, **_: Any) -> str:
    """Put the operations in place of :data:`MARKER` (the other pages pass through)."""
    if MARKER not in markdown:
        return markdown
    from app.config import Settings
    from app.main import create_app

    with tempfile.TemporaryDirectory() as tmp:
        spec = create_app(Settings(data_dir=Path(tmp) / "var")).openapi()
    return markdown.replace(MARKER, operations_markdown(spec))
