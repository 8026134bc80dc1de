"""Monitoring: what a network's stations do, epoch after epoch, against their reference.

* :mod:`.states`: the raw state of each station at one epoch (levels, significance)
  and the velocity of a displacement series;
* :mod:`.persistence`: states that hold (``k`` of the last ``m`` epochs, hysteresis)
  and the transitions a service turns into alerts;
* :mod:`.alignment`: station series cut into network epochs;
* :mod:`.reference`: the reference models (one epoch, a mean, each station's
  trajectory, the velocities of a SINEX or a table) and where they expect each station;
* :mod:`.reestimation`: a fitted model fitted again every so many days, on the data
  that was not in alarm.

All of it is pure: the service (``app``) stores what these functions return.
"""

from geodesy.monitoring.alignment import ALIGN_RULES, Alignment, AlignRule, align_series
from geodesy.monitoring.persistence import (
    DEFAULT_PERSISTENCE,
    SEVERITY,
    Held,
    Persistence,
    false_entry_rate,
    hold_states,
)
from geodesy.monitoring.reestimation import (
    Reanalysis,
    alarmed_stations,
    raw_states,
    reanalyze,
    refit_due,
    refit_model,
    refit_starts,
    refit_training,
)
from geodesy.monitoring.reference import (
    DEFAULT_NOISE,
    REFERENCE_MODELS,
    ExpectedPositions,
    MeanReference,
    ReferenceModel,
    ReferenceModelName,
    StationReference,
    TrainingWindow,
    TrajectoryReference,
)
from geodesy.monitoring.solutions import SolutionReference, VelocityTable
from geodesy.monitoring.states import (
    DEFAULT_THRESHOLDS,
    LEVELS,
    MIN_TREND_EPOCHS,
    STATES,
    State,
    StationSeries,
    StationState,
    Thresholds,
    Trend,
    linear_trend,
    station_states,
    trend_from_sums,
)
from geodesy.monitoring.track import ExpectedTrack, expected_track
from geodesy.monitoring.training import fit_reference

__all__ = [
    "ALIGN_RULES",
    "DEFAULT_NOISE",
    "DEFAULT_PERSISTENCE",
    "DEFAULT_THRESHOLDS",
    "LEVELS",
    "MIN_TREND_EPOCHS",
    "REFERENCE_MODELS",
    "SEVERITY",
    "STATES",
    "AlignRule",
    "Alignment",
    "ExpectedPositions",
    "ExpectedTrack",
    "Held",
    "MeanReference",
    "Persistence",
    "Reanalysis",
    "ReferenceModel",
    "ReferenceModelName",
    "SolutionReference",
    "State",
    "StationReference",
    "StationSeries",
    "StationState",
    "Thresholds",
    "TrainingWindow",
    "TrajectoryReference",
    "Trend",
    "VelocityTable",
    "alarmed_stations",
    "align_series",
    "expected_track",
    "false_entry_rate",
    "fit_reference",
    "hold_states",
    "linear_trend",
    "raw_states",
    "reanalyze",
    "refit_due",
    "refit_model",
    "refit_starts",
    "refit_training",
    "station_states",
    "trend_from_sums",
]
