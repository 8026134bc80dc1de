"""POST /v1/similarity: two epochs inline."""

from __future__ import annotations

from fastapi import APIRouter, Response

from app.deps import SettingsDep
from app.schemas import SimilarityRequest, SimilarityResponse
from app.services import similarity as service

router = APIRouter(tags=["similarity"])


@router.post(
    "/similarity",
    response_model=SimilarityResponse,
    summary="ML similarity of two inline epochs, with its tests (detection only if asked)",
)
def post_similarity(request: SimilarityRequest, settings: SettingsDep) -> Response:
    # serialised once by pydantic; the declared response_model documents the shape
    body = service.similarity(request, settings).model_dump_json()
    return Response(body, media_type="application/json")
