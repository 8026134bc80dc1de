"""The commands of one pair of epochs: ``estimate``, ``analyze``, ``report``, ``demo``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from geodesy.cli.common import EXIT_OK, _notes, _options, _pair, _UndecidableError
from geodesy.io import read_stations
from geodesy.options import AnalysisOptions, EstimationOptions
from geodesy.pairing import EpochPair, pair_epochs
from geodesy.report import format_deformation_report, format_similarity_report
from geodesy.report.serialize import deformation_fields, similarity_fields
from geodesy.samples import sample_path


def _cmd_estimate(args: argparse.Namespace) -> int:
    pair = _pair(args)
    result = pair.estimate(_options(args, EstimationOptions))
    _notes(pair)
    if args.json:
        fields = similarity_fields(result)
        fields["stations"] = [
            {"id": i, "residual_ecef_m": r.tolist()}
            for i, r in zip(pair.source.ids, result.residuals, strict=True)
        ]
        json.dump(fields, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(
            format_similarity_report(
                result, pair.source.ids, title=f"Similarity {args.source} -> {args.target}"
            )
        )
    return EXIT_OK


def _cmd_analyze(args: argparse.Namespace) -> int:
    pair = _pair(args)
    result = pair.analyze(_options(args, AnalysisOptions))
    _notes(pair)
    if args.json:
        json.dump(deformation_fields(result, pair.source.xyz), sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(
            format_deformation_report(result, title=f"Deformation {args.source} -> {args.target}")
        )
    if not result.decided:
        raise _UndecidableError("the analysis is undecidable (see HISTORY); exit code 4")
    return EXIT_OK


def _write_report(
    pair: EpochPair,
    options: AnalysisOptions,
    output: str | None,
    fmt: str | None,
    names: tuple[str, str],
) -> int:
    from geodesy.report.document import build_report, render_html, render_markdown, render_text

    content = build_report(pair, options, source_name=names[0], target_name=names[1])
    fmt = fmt or (
        "html"
        if output and output.endswith((".html", ".htm"))
        else "markdown"
        if output and output.endswith(".md")
        else "text"
    )
    text = {"html": render_html, "markdown": render_markdown, "text": render_text}[fmt](content)
    if output:
        Path(output).write_text(text, encoding="utf-8")
        print(f"geodesy: {fmt} report written to {Path(output).resolve()}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return EXIT_OK


def _cmd_report(args: argparse.Namespace) -> int:
    pair = _pair(args)
    _notes(pair)
    return _write_report(
        pair,
        _options(args, AnalysisOptions),
        args.output,
        args.report_format,
        (args.source, args.target),
    )


def _cmd_demo(args: argparse.Namespace) -> int:
    with sample_path("istanbul_1997-10.csv") as a, sample_path("istanbul_1998-03.csv") as b:
        pair = pair_epochs(read_stations(a), read_stations(b))
    names = ("Istanbul 1997-10", "Istanbul 1998-03")
    _write_report(pair, AnalysisOptions(), args.output, "html", names)
    print(Path(args.output).resolve())
    return EXIT_OK
