"""Robust tuning of a scenario's settings (see :mod:`omnictrl.experiments.tuning.study`)."""

from .result import TuneResult
from .spec import Objective, TuneDefinition, TuneParam, parse_objective, parse_param
from .study import TunePlan, load_tune, plan_tune, tune

__all__ = [
    "Objective",
    "TuneDefinition",
    "TuneParam",
    "TunePlan",
    "TuneResult",
    "load_tune",
    "parse_objective",
    "parse_param",
    "plan_tune",
    "tune",
]
