"""POST /v1/similarity and the computation shared with analyses."""

from __future__ import annotations

from app.config import Settings
from app.schemas import SimilarityRequest, SimilarityResponse
from app.services.convert import epoch_to_stations, response
from app.services.errors import (
    LibraryError,
)
from geodesy.budget import time_budget
from geodesy.exceptions import TimeBudgetError
from geodesy.options import AnalysisOptions, SimilarityOptions
from geodesy.pairing import pair_epochs
from geodesy.stations import StationSet


def compute(source: StationSet, target: StationSet, options: AnalysisOptions) -> SimilarityResponse:
    """Pair two epochs and run the analysis with ``options``."""
    pair = pair_epochs(source, target)
    src, tgt = pair.source, pair.target
    result = pair.analyze(options)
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
    return response(result, src.xyz, notes)


def similarity(request: SimilarityRequest, settings: Settings) -> SimilarityResponse:
    """The analysis of two inline epochs, within ``settings.sync_budget_s``."""
    source = epoch_to_stations(request.source, "source", settings.max_stations)
    target = epoch_to_stations(request.target, "target", settings.max_stations)
    try:
        with time_budget(settings.sync_budget_s):
            return compute(source, target, SimilarityOptions.from_mapping(request.model_dump()))
    except TimeBudgetError as err:
        detail = (
            f"{err} (GEODESY_SYNC_BUDGET_S); upload the two epochs (POST /v1/datasets) and "
            "POST /v1/analyses, which goes on as a background job past the budget"
        )
        raise LibraryError.of(err, detail) from None
