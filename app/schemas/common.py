"""Types, the base model, problem documents and the option models every resource shares."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, Strict, create_model

from geodesy.epochs import EPOCH_RANGE_YEARS, parse_epoch
from geodesy.options import (
    AnalysisOptions,
    EstimationOptions,
    OptionField,
    SimilarityOptions,
    option_fields,
)

# strict scalars: no numeric strings, no booleans as numbers (ints are fine as floats)
Number = Annotated[float, Strict()]

Integer = Annotated[int, Strict()]

Flag = Annotated[bool, Strict()]

Vector3 = tuple[Number, Number, Number]

Matrix3 = tuple[Vector3, Vector3, Vector3]

List3 = Annotated[list[float], Field(min_length=3, max_length=3)]  # output vectors (built in bulk)

NullableList3 = Annotated[list[float | None], Field(min_length=3, max_length=3)]

List3x3 = Annotated[list[List3], Field(min_length=3, max_length=3)]


class Model(BaseModel):
    model_config = ConfigDict(extra="forbid", ser_json_inf_nan="null")


def _valid_epoch(text: str) -> str:
    parse_epoch(text)  # EpochError (a ValueError) names the problem
    return text


EpochText = Annotated[
    str,
    Field(
        min_length=1,
        max_length=40,
        description=f"ISO date or decimal year, between {EPOCH_RANGE_YEARS[0]:g} and "
        f"{EPOCH_RANGE_YEARS[1]:g}.",
    ),
    AfterValidator(_valid_epoch),
]

FrameName = Annotated[
    str,
    Field(min_length=1, max_length=32, pattern=r"^[\x21-\x7e]+$", description="e.g. ITRF2014."),
]


class Problem(BaseModel):
    """An RFC 9457 problem document (``application/problem+json``)."""

    model_config = ConfigDict(extra="allow")
    type: str = Field(description="URI of the problem type.")
    title: str
    status: int = Field(description="The HTTP status code.")
    detail: str = Field(description="What went wrong, naming the field, file, line or station.")
    instance: str = Field(description="The request path.")


def _problem(description: str) -> dict[str, Any]:
    return {
        "description": description,
        "content": {"application/problem+json": {"schema": Problem.model_json_schema()}},
    }


COMMON_ERRORS: dict[int | str, dict[str, Any]] = {
    400: _problem("The body is not valid JSON or multipart form data."),
    401: _problem("No API key (the service has keys)."),
    403: _problem("The API key is not valid."),
    404: _problem("No such resource."),
    405: _problem("Method not allowed (the Allow header lists the methods)."),
    408: _problem("The request body did not arrive in time."),
    413: _problem("The request body is over the size limit."),
    422: _problem("Invalid request or data; the detail names the field, file, line or station."),
    429: _problem("The job queue is full; retry later."),
    500: _problem("Internal error: only a request id, which the server log has."),
}
"""Error responses every route may give, declared in the OpenAPI document."""


def _strict(f: OptionField) -> Any:
    """The option's type with strict scalars (bounds and choices kept)."""
    if f.kind is tuple:
        return Vector3 | None if f.nullable else Vector3
    if f.kind in (bool, int, float):
        return Annotated[f.annotation, Strict()]
    return f.annotation


def _options_model(cls: type, name: str, doc: str) -> type[Model]:
    """A request model with one field per option of the library's options class ``cls``.

    Names, types, bounds, defaults and descriptions all come from
    :mod:`geodesy.options`, so the service states no default of its own.
    """
    definitions: dict[str, Any] = {
        f.name: (_strict(f), Field(f.default, description=f.doc)) for f in option_fields(cls)
    }
    return create_model(name, __base__=Model, __doc__=doc, **definitions)


# mypy cannot see the fields of a model built at run time; the classes below are real
# pydantic models (FastAPI and the OpenAPI document see every field).
EstimationOptionsIn: Any = _options_model(
    EstimationOptions, "EstimationOptionsIn", "Estimation options (geodesy.EstimationOptions)."
)

AnalysisOptionsIn: Any = _options_model(
    AnalysisOptions, "AnalysisOptionsIn", "Analysis options (geodesy.AnalysisOptions)."
)

SimilarityOptionsIn: Any = _options_model(
    SimilarityOptions,
    "SimilarityOptionsIn",
    "Options of POST /v1/similarity (geodesy.SimilarityOptions: no detection unless asked).",
)
