"""POST /v1/triangulations: correspondences + cameras [+ plane] -> 3-D points with covariances."""

from __future__ import annotations

from fastapi import APIRouter

from app.deps import SettingsDep
from app.schemas import TriangulationRequest, TriangulationResponse
from app.services.triangulation import triangulations

router = APIRouter(tags=["photogrammetry"])


@router.post(
    "/triangulations",
    response_model=TriangulationResponse,
    summary="Optimal two-view triangulation",
)
def post_triangulations(
    request: TriangulationRequest, settings: SettingsDep
) -> TriangulationResponse:
    return triangulations(request, settings.sync_budget_s)
