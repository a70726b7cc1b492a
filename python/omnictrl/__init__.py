"""omnictrl: constrained trajectory-tracking control of a three-wheeled omnidirectional robot.

The public API:

* :func:`load_scenario`, :func:`list_scenarios`, :class:`Scenario`: scenario
  files, their defaults and validation;
* :func:`simulate` and :class:`SimResult`: running a scenario in the native
  core and reading its trajectory;
* :class:`Controller`: the controller of a scenario, for a loop of your own;
* :func:`tune`: robust tuning of a scenario's settings (needs the
  ``studies`` extra: Optuna), returning a :class:`~omnictrl.experiments.tuning.TuneResult`
  with the Pareto front, ``best(objective)`` and ``to_pandas()``;
* :class:`ConfigError`: every invalid configuration value.

Importing the package needs numpy only; plotting imports matplotlib on use.
"""

from __future__ import annotations

from ._version import __version__
from .errors import ConfigError
from .run.controller import Controller
from .run.simulate import SimResult, simulate
from .scenario import Scenario, list_scenarios, load_scenario

__all__ = [
    "ConfigError",
    "Controller",
    "Scenario",
    "SimResult",
    "__version__",
    "list_scenarios",
    "load_scenario",
    "simulate",
    "tune",
]


def __getattr__(name: str) -> object:
    """:func:`tune` is imported on first use (it brings the studies' modules)."""
    if name == "tune":
        from .experiments.tuning import tune

        return tune
    raise AttributeError(f"module 'omnictrl' has no attribute {name!r}")
