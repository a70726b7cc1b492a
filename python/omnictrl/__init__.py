"""omnictrl: constrained trajectory-tracking control of omnidirectional robots of 3 to 8 wheels.

The public API:

* :func:`load_scenario`, :func:`list_scenarios`, :class:`Scenario`: scenario
  files, their defaults and validation;
* :func:`simulate` and :class:`SimResult`: running a scenario in the native
  core and reading its trajectory;
* :class:`Controller`: the controller of a scenario, for a loop of your own;
* the studies, each returning its results as data (tables as pandas
  frames); :mod:`omnictrl.output.study_reports`,
  :mod:`omnictrl.output.compare_report` and :mod:`omnictrl.output.tune_report`
  write their files and reports:

  - :func:`compare` (``compare(scenario, controllers)``): several
    controllers on one scenario, a
    :class:`~omnictrl.experiments.compare.ComparisonResult`;
  - :func:`monte_carlo` (``monte_carlo(scenario, variations, samples=...)``):
    randomly perturbed copies of a scenario, a
    :class:`~omnictrl.experiments.montecarlo.StudyResult`;
  - :func:`sweep` (``sweep(scenario, grid)``): every point of a grid of
    settings, a :class:`~omnictrl.experiments.sweep.SweepResult`;
  - :func:`faults` (``faults(scenario, faults, controllers=...)``): faults ×
    sizes × controllers, a :class:`~omnictrl.experiments.faults.FaultStudy`;
  - :func:`tune`: robust tuning of a scenario's settings (needs the
    ``studies`` extra: Optuna), returning a
    :class:`~omnictrl.experiments.tuning.TuneResult` with the Pareto front,
    ``best(objective)`` and ``to_pandas()``;

  compare and faults close their loops on a :class:`~omnictrl.run.plants.Plant`
  (``plant=``): the core's rigid-body model by default, or
  ``omnictrl.mujoco.MujocoPlant()``;
* :class:`ConfigError`: every invalid configuration value.

Importing the package needs numpy only; the studies are imported on first
use, plotting imports matplotlib on use.

Examples
--------
>>> import omnictrl
>>> study = omnictrl.monte_carlo(  # doctest: +SKIP
...     "paper", ["plant.m=30%", "initial.q=0.05"], samples=50, seed=1
... )
>>> study.held_fraction()  # doctest: +SKIP
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ._version import __version__
from .errors import ConfigError
from .run.controller import Controller
from .run.simulate import SimResult, simulate
from .scenario import Scenario, list_scenarios, load_scenario

if TYPE_CHECKING:
    from .experiments.compare import compare
    from .experiments.faults import fault_study as faults
    from .experiments.montecarlo import monte_carlo
    from .experiments.sweep import sweep
    from .experiments.tuning import tune

__all__ = [
    "ConfigError",
    "Controller",
    "Scenario",
    "SimResult",
    "__version__",
    "compare",
    "faults",
    "list_scenarios",
    "load_scenario",
    "monte_carlo",
    "simulate",
    "sweep",
    "tune",
]


def __getattr__(name: str) -> object:
    """The studies are imported on first use (they bring the experiment engine)."""
    if name == "compare":
        from .experiments.compare import compare

        return compare
    if name == "faults":
        from .experiments.faults import fault_study

        return fault_study
    if name == "monte_carlo":
        from .experiments.montecarlo import monte_carlo

        return monte_carlo
    if name == "sweep":
        from .experiments.sweep import sweep

        return sweep
    if name == "tune":
        from .experiments.tuning import tune

        return tune
    raise AttributeError(f"module 'omnictrl' has no attribute {name!r}")
