"""POST /v1/similarity and the computation shared with analyses."""

from __future__ import annotations

from app.config import Settings
from app.schemas import Options, SimilarityRequest, SimilarityResponse
from app.services.convert import epoch_to_stations, response
from geodesy.stations import StationSet, pair_epochs


def compute(source: StationSet, target: StationSet, options: Options) -> SimilarityResponse:
    """Pair two epochs and run the analysis with ``options``."""
    pair = pair_epochs(source, target)
    src, tgt = pair.source, pair.target
    result = pair.analyze(
        alpha=options.alpha,
        detection=options.detection,
        method=options.method,
        model=options.model,
        initial=options.initial,
        conditioning=options.conditioning,
    )
    notes = [*src.notes, *tgt.notes, *pair.notes]
    notes += (
        [f"only in source, left out: {', '.join(pair.only_in_source)}"]
        if pair.only_in_source
        else []
    )
    notes += (
        [f"only in target, left out: {', '.join(pair.only_in_target)}"]
        if pair.only_in_target
        else []
    )
    return response(result, options.uncertainty, src.xyz, notes)


def similarity(request: SimilarityRequest, settings: Settings) -> SimilarityResponse:
    source = epoch_to_stations(request.source, "source", settings.max_stations)
    target = epoch_to_stations(request.target, "target", settings.max_stations)
    return compute(source, target, request)
