"""The options of the estimators and of the deformation analysis, defined once.

Every option is a field of a frozen dataclass that states its default, its
meaning (with the unit) and its bounds. The library functions accept these
objects (``options=``), and the command line (:mod:`geodesy.cli`) and the REST
service (``app.schemas``) build their flags and request fields from
:func:`option_fields`, so that a default is written in exactly one place.

* :class:`EstimationOptions`: how the similarity is estimated and which
  covariance is reported (:func:`geodesy.estimate_similarity`).
* :class:`AnalysisOptions`: the estimation options plus the tests and the
  stable-point detection (:func:`geodesy.analyze_deformation`).

Examples
--------
>>> opts = AnalysisOptions(method="gauss_newton", alpha=0.01)
>>> opts.estimation
EstimationOptions(method='gauss_newton', model='similarity', initial='isotropic', tol=1e-12, \
max_iter=100, conditioning=True, centre=None, uncertainty='apriori', covariance='full')
>>> AnalysisOptions(alpha=2.0)
Traceback (most recent call last):
...
geodesy.exceptions.OptionError: AnalysisOptions: `alpha` must be < 1, got 2.0.

Seed 001: T. Honda, H. Niitsuma, K. Kanatani, "Optimal computation of 3-D similarity:
Gauss-Newton vs. Gauss-Helmert", IPSJ SIG Technical Report (CVIM), 2011.
"""

from __future__ import annotations

import json
import math
import numbers
import operator
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields
from functools import cache
from types import NoneType, UnionType
from typing import (
    Annotated,
    Any,
    Literal,
    Self,
    TypeVar,
    Union,
    get_args,
    get_origin,
    get_type_hints,
)

from annotated_types import Ge, Gt, Le, Lt

from geodesy.exceptions import OptionError

Method = Literal[
    "modified_gauss_helmert", "gauss_helmert", "gauss_helmert_full", "gauss_newton", "isotropic"
]
METHODS: tuple[Method, ...] = get_args(Method)
TransformModel = Literal["similarity", "rigid", "translation"]
MODELS: tuple[TransformModel, ...] = get_args(TransformModel)
Initial = Literal["isotropic", "identity"]
INITIALS: tuple[Initial, ...] = get_args(Initial)
Detection = Literal["exclusion", "robust", "combinatorial", "none"]
DETECTIONS: tuple[Detection, ...] = get_args(Detection)
Uncertainty = Literal["apriori", "aposteriori"]
UNCERTAINTIES: tuple[Uncertainty, ...] = get_args(Uncertainty)
Covariance = Literal["full", "blocks"]
COVARIANCES: tuple[Covariance, ...] = get_args(Covariance)

Vector3 = tuple[float, float, float]
OptionsT = TypeVar("OptionsT", bound="_Options")
_BOUNDS = {Gt: "gt", Ge: "ge", Lt: "lt", Le: "le"}
MAX_ITERATIONS = 1000
"""Largest ``max_iter`` (Gauss-Newton and Gauss-Helmert iterations of one estimate)."""
_COMPARE = {
    "gt": (">", operator.gt),
    "ge": (">=", operator.ge),
    "lt": ("<", operator.lt),
    "le": ("<=", operator.le),
}


def _doc(text: str) -> dict[str, str]:
    """Field metadata: what the option does, with its unit."""
    return {"doc": text}


@dataclass(frozen=True)
class OptionField:
    """One option as the CLI and the service see it.

    Attributes
    ----------
    name : str
        Field name (the JSON field; the CLI flag is ``--name-with-dashes``).
    annotation : object
        The full type, constraints included (``Annotated[float, Gt(0)]``).
    kind : type
        ``bool``, ``int``, ``float``, ``str`` (one of ``choices``) or ``tuple``
        (three floats).
    nullable : bool
        ``None`` is allowed (and means what ``doc`` says).
    default : object
    doc : str
        What the option does, with its unit.
    choices : tuple of str or None
    bounds : mapping
        ``{"gt": 0.0, "lt": 1.0}``-style limits of a number.
    """

    name: str
    annotation: Any
    kind: type
    nullable: bool
    default: Any
    doc: str
    choices: tuple[str, ...] | None
    bounds: Mapping[str, float]


def option_fields(cls: type) -> tuple[OptionField, ...]:
    """The fields of an options class, in declaration order."""
    return _fields_of(cls)


@cache
def _fields_of(cls: Any) -> tuple[OptionField, ...]:
    hints = get_type_hints(cls, include_extras=True)
    out = []
    for f in fields(cls):
        annotation = hints[f.name]
        base, nullable = annotation, False
        if get_origin(base) in (Union, UnionType):
            args = [a for a in get_args(base) if a is not NoneType]
            base, nullable = args[0], True
        bounds: dict[str, float] = {}
        if get_origin(base) is Annotated:
            base, *extras = get_args(base)
            for c in extras:
                key = _BOUNDS[type(c)]
                bounds[key] = float(getattr(c, key))
        choices = None
        kind: type = base
        if get_origin(base) is Literal:
            choices, kind = tuple(get_args(base)), str
        elif get_origin(base) is tuple:
            kind = tuple
        out.append(
            OptionField(
                f.name, annotation, kind, nullable, f.default, f.metadata["doc"], choices, bounds
            )
        )
    return tuple(out)


def _checked(owner: str, spec: OptionField, value: Any) -> Any:
    """``value`` validated against ``spec`` and normalised (float, tuple of floats)."""
    where = f"{owner}: `{spec.name}`"
    if value is None:
        if spec.nullable:
            return None
        raise OptionError(f"{where} must not be None.")
    if spec.choices is not None:
        if value not in spec.choices:
            raise OptionError(f"{where} must be one of {spec.choices}, got {value!r}.")
        return value
    if spec.kind is bool:
        if not isinstance(value, bool):
            raise OptionError(f"{where} must be true or false, got {value!r}.")
        return value
    if spec.kind is tuple:
        items = () if isinstance(value, str | bytes) or not isinstance(value, Iterable) else value
        items = tuple(items)
        if len(items) != 3:
            raise OptionError(f"{where} must be 3 numbers, got {value!r}.")
        return tuple(_number(where, v) for v in items)
    if spec.kind is int:
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise OptionError(f"{where} must be an integer, got {value!r}.")
        value = int(value)
    else:
        value = _number(where, value)
    for key, limit in spec.bounds.items():
        symbol, holds = _COMPARE[key]
        if not holds(value, limit):
            raise OptionError(f"{where} must be {symbol} {limit:g}, got {value!r}.")
    return value


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise OptionError(f"{where} must be a number, got {value!r}.")
    if not math.isfinite(value):
        raise OptionError(f"{where} must be finite, got {value!r}.")
    return float(value)


def resolve(options: OptionsT | None, keywords: OptionsT, owner: str) -> OptionsT:
    """``options`` if given, else the options built from a function's keywords.

    Giving both is an error unless every keyword is at its default (the keywords
    are then the default options and carry nothing).
    """
    if options is None:
        return keywords
    if not isinstance(options, type(keywords)):
        raise OptionError(
            f"{owner}: options= must be of type {type(keywords).__name__}, "
            f"got {type(options).__name__}."
        )
    if keywords != type(keywords)():
        raise OptionError(f"{owner}: give the options as options= or as keywords, not both.")
    return options


class _Options:
    """Validation and conversions shared by the options classes."""

    def __post_init__(self) -> None:
        for spec in option_fields(type(self)):
            value = _checked(type(self).__name__, spec, getattr(self, spec.name))
            object.__setattr__(self, spec.name, value)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> Self:
        """The options named in ``values`` (other keys are ignored; absent ones default)."""
        names = {f.name for f in option_fields(cls)}
        return cls(**{k: v for k, v in values.items() if k in names})

    def as_dict(self) -> dict[str, Any]:
        """Field name -> value (JSON-ready: the centre is a list)."""
        return {
            f.name: list(v) if isinstance(v := getattr(self, f.name), tuple) else v
            for f in option_fields(type(self))
        }


@dataclass(frozen=True, kw_only=True)
class EstimationOptions(_Options):
    """How :func:`geodesy.estimate_similarity` fits the similarity, and what it reports."""

    method: Method = field(
        default="modified_gauss_helmert",
        metadata=_doc(
            "Estimator (seed 001): modified_gauss_helmert (sec. 6), gauss_helmert (sec. 5, "
            "reduced eq. 37), gauss_helmert_full (eq. 34, validation path), gauss_newton "
            "(sec. 3, eq. 23) or isotropic (closed form of sec. 7, not ML for anisotropic data).",
        ),
    )
    model: TransformModel = field(
        default="similarity",
        metadata=_doc(
            "Parameters estimated: similarity (7), rigid (6, scale fixed at 1) or "
            "translation (3); dof = 3n - m.",
        ),
    )
    initial: Initial = field(
        default="isotropic",
        metadata=_doc(
            "Initial value of the iterations: the isotropic closed form, or the identity "
            "(R = I, s = 1, t = 0) of the seed's tables.",
        ),
    )
    tol: Annotated[float, Ge(0)] = field(
        default=1e-12,
        metadata=_doc(
            "Convergence when the relative change of J is at most tol (dimensionless); "
            "without conditioning J is noisy from the 8th digit and tol must be looser.",
        ),
    )
    max_iter: Annotated[int, Ge(1), Le(MAX_ITERATIONS)] = field(
        default=100,
        metadata=_doc(
            "Iteration cap; reaching it is a convergence error (exit code 4, 422). At most "
            f"{MAX_ITERATIONS}: converging problems take under 20, and the cap bounds the "
            "work one request can ask for."
        ),
    )
    conditioning: bool = field(
        default=True,
        metadata=_doc(
            "Centre, scale and use the displacement form internally; false reproduces the "
            "seed's computation on raw coordinates (J noisy from the 8th digit).",
        ),
    )
    centre: Vector3 | None = field(
        default=None,
        metadata=_doc(
            "Reference point X, Y, Z for centring (m); null: the source centroid. The result "
            "does not depend on it beyond rounding.",
        ),
    )
    uncertainty: Uncertainty = field(
        default="apriori",
        metadata=_doc(
            "Which covariance the results report: the input covariances taken as absolute "
            "(apriori) or scaled by the variance factor 2J/dof (aposteriori).",
        ),
    )
    covariance: Covariance = field(
        default="full",
        metadata=_doc(
            "Correlations: full uses the full (3n, 3n) covariances and the cross covariance "
            "where given (SINEX files carry them); blocks keeps each station's 3x3 block "
            "only, as older tools do. With blocks given, both are the same.",
        ),
    )


_DETECTION = (
    "Stable-point detection: exclusion (iterative data snooping), robust (Huber "
    "reweighting), combinatorial (largest passing subset, n <= 16, exact with "
    "pruning) or none (test only)."
)


@dataclass(frozen=True, kw_only=True)
class AnalysisOptions(EstimationOptions):
    """:class:`EstimationOptions` plus the tests of :func:`geodesy.analyze_deformation`."""

    detection: Detection = field(default="exclusion", metadata=_doc(_DETECTION))
    alpha: Annotated[float, Gt(0), Lt(1)] = field(
        default=0.05,
        metadata=_doc("Significance level of every test, global and per station."),
    )
    power: Annotated[float, Gt(0), Lt(1)] = field(
        default=0.80,
        metadata=_doc("Power 1 - beta the minimal detectable displacements refer to."),
    )
    variance_known: bool = field(
        default=True,
        metadata=_doc(
            "Covariances are absolute (chi-square tests); false: known up to a factor "
            "(F tests with prior_variance and prior_dof).",
        ),
    )
    prior_variance: Annotated[float, Gt(0)] = field(
        default=1.0,
        metadata=_doc("A-priori variance factor of the covariances (dimensionless)."),
    )
    prior_dof: Annotated[float, Gt(0)] | None = field(
        default=None,
        metadata=_doc(
            "Degrees of freedom of prior_variance for the F tests; null: infinite (the "
            "prior variance is exact, chi-square tests).",
        ),
    )

    @property
    def estimation(self) -> EstimationOptions:
        """The estimation part (what every fit of the analysis uses)."""
        return EstimationOptions.from_mapping(self.as_dict())


@dataclass(frozen=True, kw_only=True)
class SimilarityOptions(AnalysisOptions):
    """:class:`AnalysisOptions` of the similarity of every station given, with its tests:
    detection is off unless asked. What ``POST /v1/similarity`` takes; its similarity is
    that of ``geodesy estimate`` (:class:`EstimationOptions`), detection being what
    ``geodesy analyze`` and ``POST /v1/analyses`` are for."""

    detection: Detection = field(default="none", metadata=_doc(_DETECTION))


def options_table() -> str:
    """The options as a Markdown table: default, CLI flag, JSON field, meaning.

    What ``geodesy options`` prints and the README shows (a test keeps them equal).
    """
    estimation = {f.name for f in option_fields(EstimationOptions)}
    similarity = {f.name: f.default for f in option_fields(SimilarityOptions)}
    rows = [
        "| option | default | CLI flag | JSON field | kind | what |",
        "|---|---|---|---|---|---|",
    ]
    for f in option_fields(AnalysisOptions):
        flag = "--" + f.name.replace("_", "-")
        if f.kind is bool:
            flag = f"{flag} / --no-{f.name.replace('_', '-')}"
        default = f"`{json.dumps(f.default)}`"
        if (other := similarity[f.name]) != f.default:
            default += f" (`POST /v1/similarity`: `{json.dumps(other)}`)"
        used = "estimation" if f.name in estimation else "analysis"
        rows.append(f"| `{f.name}` | {default} | `{flag}` | `{f.name}` | {used} | {f.doc} |")
    return "\n".join(rows) + "\n"
