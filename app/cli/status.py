"""``geodesy monitor alerts|status|report``: what a network says, for a terminal or a page."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from app.cli.networks import _service
from app.schemas import StatusOut
from geodesy.cli import EXIT_OK
from geodesy.report.monitoring import render_monitoring_html


def _cmd_alerts(args: argparse.Namespace) -> int:
    networks, _ = _service(args)
    net = networks.by_name(args.name)
    alerts = networks.alerts(net.id)
    if args.json:
        print(json.dumps([a.model_dump() for a in alerts], indent=2))
        return EXIT_OK
    for a in alerts:
        start = "" if a.run_start_epoch is None else f" (since {a.run_start_epoch:.5f})"
        print(f"{a.epoch:.5f} {a.station}: {a.previous_state} -> {a.state}{start}")
    return EXIT_OK


def _fmt(values: Sequence[float | None] | None, width: int = 7) -> str:
    if values is None or any(v is None for v in values):
        return " ".join("-".rjust(width) for _ in range(3))
    return " ".join(f"{v:{width}.1f}" for v in values if v is not None)


def format_status(name: str, status: StatusOut) -> str:
    """The status as a table for a terminal (mm, mm/yr)."""
    comps = "e n u" if status.axes != "xyz" else "x y z"
    c = comps.split()
    head = (
        f"{'station':<10} {'state':<8} {'epoch':>10} "
        + " ".join(f"{'d' + k + '_mm':>7}" for k in c)
        + " "
        + " ".join(f"{'s' + k + '_mm':>7}" for k in c)
        + f" {'p':>9} "
        + " ".join(f"{'v' + k + '_mm/yr':>10}" for k in c)
    )
    ref = "-" if status.reference_epoch is None else f"{status.reference_epoch:.5f}"
    latest = "-" if status.latest_epoch is None else f"{status.latest_epoch:.5f}"
    lines = [f"network {name}: reference epoch {ref}, latest epoch {latest}", head]
    for s in status.stations:
        epoch = "-" if s.epoch is None else f"{s.epoch:.4f}"
        p = "-" if s.p_value is None else f"{s.p_value:.3g}"
        lines.append(
            f"{s.id:<10} {s.state:<8} {epoch:>10} {_fmt(s.displacement_enu_mm)} "
            f"{_fmt(s.sigma_enu_mm)} {p:>9} {_fmt(s.velocity_enu_mm_per_yr, 10)}"
        )
    return "\n".join(lines) + "\n"


def _cmd_status(args: argparse.Namespace) -> int:
    networks, _ = _service(args)
    net = networks.by_name(args.name)
    status = networks.status(net.id)
    if args.json:
        print(status.model_dump_json(indent=2))
    else:
        sys.stdout.write(format_status(net.name, status))
    return EXIT_OK


def _cmd_report(args: argparse.Namespace) -> int:
    networks, _ = _service(args)
    net = networks.by_name(args.name)
    Path(args.output).write_text(render_monitoring_html(networks.report(net.id)))
    print(Path(args.output).resolve())
    return EXIT_OK
