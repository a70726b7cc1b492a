"""Scenario files: schema, defaults, validation, overrides and serialisation.

A scenario is a TOML file with the sections ``[plant]``, ``[model]``,
``[controller]``, ``[reference]``, ``[disturbance]``, ``[noise]``,
``[initial]`` and ``[sim]``, plus the top-level keys ``name`` and
``description``. Every section and every key is optional: what a file leaves
out takes the value of the paper's simulation. :func:`load_scenario` reads a
file or a built-in scenario, applies ``section.key=value`` overrides,
validates everything and returns a frozen :class:`Scenario`.

The schema is a set of pydantic models (:mod:`.sections`, :mod:`.reference`):
each field's type, default, range, unit and description are declared once,
there. Validation happens before anything runs, in layers, every one raising
:class:`omnictrl.ConfigError` with the dotted field name (``"plant.m"``,
``"controller.k1"``, ...) and reporting every problem it finds at once:

* the schema (unknown sections and keys, with the nearest valid name
  suggested), types, vector lengths, ranges, and the rules between related
  fields (torque limits, waypoint times, the shape of the initial RBF
  weights, the noise bandwidth against the sampling rate): whenever a
  :class:`Scenario` is built;
* an invertible input matrix B and an initial state inside the barrier
  bounds, then the native core's own check of the complete configuration
  (``omnictrl._core.validate``), once per load, when the core is built
  (:attr:`Scenario.core_checked`).

:func:`feasibility` adds warnings (never errors) about a valid scenario that
is likely to perform badly: the state bounds its error bounds imply, the
torque its reference needs, and a controller period too long for its gains.

Modules: :mod:`.fields` (field types and what the schema says about each),
:mod:`.sections` and :mod:`.reference` (the models), :mod:`.model` (the
:class:`Scenario`), :mod:`.messages` (error messages), :mod:`.checks`
(model and core checks), :mod:`.overrides`, :mod:`.io` (built-in scenarios
and files), :mod:`.toml` (writing), :mod:`.feasibility` and :mod:`.docs`
(``docs/scenarios.md``, generated from the schema).
"""

from __future__ import annotations

from .checks import convert_core_error, core_error_type, initial_errors, load_core
from .feasibility import (
    FEASIBILITY_SAMPLES,
    H_PEAK,
    MAX_DT_RATE,
    NOISE_BOUND_FRACTION,
    Feasibility,
    feasibility,
    feasibility_report,
)
from .fields import (
    MAX_DT,
    MAX_RBF_NODES,
    MAX_SEED,
    MAX_SINES,
    MAX_STEPS,
    MAX_SUBSTEPS,
    MAX_WAYPOINTS,
    FieldSpec,
    Vec3,
    Weights,
)
from .io import builtin_scenarios, list_scenarios, load_scenario
from .messages import specs
from .model import Scenario
from .overrides import apply_changes, apply_overrides, parse_override, parse_path
from .reference import (
    REFERENCE_TYPES,
    CircleReference,
    LemniscateReference,
    Reference,
    SinusoidReference,
    WaypointsReference,
)
from .sections import (
    CONTROLLER_GROUPS,
    ControllerParams,
    Disturbance,
    InitialState,
    MeasurementNoise,
    ModelCoefficients,
    PlantParams,
    SimSettings,
    sine_rows,
)

_initial_errors = initial_errors
_load_core = load_core

__all__ = [
    "CONTROLLER_GROUPS",
    "FEASIBILITY_SAMPLES",
    "H_PEAK",
    "MAX_DT",
    "MAX_DT_RATE",
    "MAX_RBF_NODES",
    "MAX_SEED",
    "MAX_SINES",
    "MAX_STEPS",
    "MAX_SUBSTEPS",
    "MAX_WAYPOINTS",
    "NOISE_BOUND_FRACTION",
    "REFERENCE_TYPES",
    "CircleReference",
    "ControllerParams",
    "Disturbance",
    "Feasibility",
    "FieldSpec",
    "InitialState",
    "LemniscateReference",
    "MeasurementNoise",
    "ModelCoefficients",
    "PlantParams",
    "Reference",
    "Scenario",
    "SimSettings",
    "SinusoidReference",
    "Vec3",
    "WaypointsReference",
    "Weights",
    "apply_changes",
    "apply_overrides",
    "builtin_scenarios",
    "convert_core_error",
    "core_error_type",
    "feasibility",
    "feasibility_report",
    "initial_errors",
    "list_scenarios",
    "load_scenario",
    "parse_override",
    "parse_path",
    "sine_rows",
    "specs",
]
