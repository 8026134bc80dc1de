"""The path templates of the OpenAPI document: which template a request path is, and the
methods it allows (for 405 ``Allow`` and for the route label of logs and metrics)."""

from __future__ import annotations

import re
from dataclasses import dataclass

from fastapi import FastAPI


@dataclass(frozen=True)
class Template:
    pattern: re.Pattern[str]
    path: str
    methods: tuple[str, ...]


def templates(app: FastAPI) -> tuple[Template, ...]:
    """Every documented path template (computed once per app)."""
    table = getattr(app.state, "path_templates", None)
    if table is None:
        table = tuple(
            Template(
                re.compile("^" + re.sub(r"\{[^}/]+\}", "[^/]+", path) + "$"),
                path,
                tuple(sorted(m.upper() for m in methods)),
            )
            for path, methods in app.openapi()["paths"].items()
        )
        app.state.path_templates = table
    return table


def template_of(app: FastAPI, path: str) -> str:
    """The template ``path`` matches (``"unmatched"`` for none: docs, unknown paths)."""
    return next((t.path for t in templates(app) if t.pattern.match(path)), "unmatched")


def allowed_methods(app: FastAPI, path: str) -> list[str]:
    """The methods of the templates ``path`` matches."""
    return sorted({m for t in templates(app) if t.pattern.match(path) for m in t.methods})
