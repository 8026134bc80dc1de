"""``geodesy batch``: many epochs against one reference, as the batch CSV."""

from __future__ import annotations

import argparse
import sys
from functools import partial
from pathlib import Path

import numpy as np

from geodesy._words import counted
from geodesy.cli.common import EXIT_OK, _ids, _options, _select, progress
from geodesy.io import read_stations
from geodesy.options import EstimationOptions
from geodesy.reprocess import reprocess, write_estimates_csv


def _cmd_batch(args: argparse.Namespace) -> int:
    read = partial(
        read_stations, format=args.format, frame=args.frame, constraints=args.constraints
    )
    reference = read(args.reference)
    options = _options(args, EstimationOptions)
    bar = progress(len(args.files), "batch")
    try:
        estimates = reprocess(
            reference,
            args.files,
            read,
            options,
            select=partial(_select, include=_ids(args.include), exclude=_ids(args.exclude)),
            scheduler=args.scheduler,
            progress=bar.update,
        )
    finally:
        bar.close()
    epochs, params, sigmas = [], [], []
    for e in estimates:
        if e.error is not None:
            print(f"geodesy: {e.key}: {e.error}", file=sys.stderr)
        elif e.epoch is not None and e.parameters is not None and e.sigmas is not None:
            epochs.append(e.epoch)
            params.append(e.parameters)
            sigmas.append(e.sigmas)
    with open(args.output, "w", newline="") as fh:
        count = write_estimates_csv(fh, estimates)
    written = counted(count, "epoch")
    print(f"geodesy: {written} written to {Path(args.output).resolve()}", file=sys.stderr)
    if args.plot and epochs:
        from geodesy.report import figures

        Path(args.plot).write_bytes(
            figures.time_series(np.array(epochs), np.array(params), np.array(sigmas))
        )
        print(f"geodesy: plot written to {Path(args.plot).resolve()}", file=sys.stderr)
    return EXIT_OK
