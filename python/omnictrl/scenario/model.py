"""The :class:`Scenario`: a complete, validated, immutable scenario."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydantic import Field, PrivateAttr, ValidationError, model_validator

from .. import noise as _noise
from ..errors import ConfigError
from . import checks, messages
from .faults import Faults, core_faults
from .fields import MAX_WHEELS, MIN_WHEELS, shown
from .reference import ReferenceField, SinusoidReference
from .robot import (
    Robot,
    core_robot,
    default_per_wheel,
    per_wheel_errors,
    wheel_count_of,
)
from .sections import (
    ControllerParams,
    Disturbance,
    InitialState,
    MeasurementNoise,
    PlantParams,
    Section,
    SimSettings,
    round_half_away,
)
from .tables import file_table, plain, section_table

__all__ = ["Scenario"]


class Scenario(Section):
    """A complete, validated scenario.

    Build one with :func:`~omnictrl.scenario.load_scenario` (or
    :meth:`from_toml`, :meth:`from_dict`); ``Scenario()`` is the paper's
    scenario with every default. Instances are immutable pydantic models,
    validated when built: the loaders and :meth:`with_values` raise a
    :class:`~omnictrl.ConfigError` that lists every problem (direct
    construction, ``Scenario(plant=...)``, raises pydantic's
    ``ValidationError``, a ``ValueError`` too). Derive variants with
    :meth:`with_values` or :meth:`with_overrides`. :attr:`core_checked` tells whether the checks
    that need the model and the native core's check have passed on this
    very object (as after every load), so that callers need not run them
    again; :meth:`validate` runs them when they have not.

    Attributes
    ----------
    name : str
        Scenario name (the ``name`` key, else the file's stem).
    description : str
        One-line description.
    plant : PlantParams
        The simulated robot.
    model : PlantParams or None
        The controller's nominal model; ``None`` means "equal to ``plant``".
    robot : Robot
        The robot's wheels.
    controller : ControllerParams
        Controller gains, bounds and options (per-wheel keys: one value per
        wheel of ``robot``).
    reference : Reference
        Reference trajectory (one of the ``REFERENCE_TYPES``, by its ``type``).
    disturbance : Disturbance
        Disturbance acting on the plant.
    noise : MeasurementNoise
        Noise on the controller's measurements.
    initial : InitialState
        Initial state.
    sim : SimSettings
        Duration, step, integration settings and seed.
    faults : Faults
        Faults injected into the run (none by default).
    """

    name: str = Field("custom", description="scenario name", strict=True)
    description: str = Field("", description="one-line description", strict=True)
    plant: PlantParams = Field(default_factory=PlantParams)
    model: PlantParams | None = None
    robot: Robot = Field(default_factory=Robot)
    controller: ControllerParams = Field(default_factory=ControllerParams)
    reference: ReferenceField = Field(default_factory=SinusoidReference)
    disturbance: Disturbance = Field(default_factory=Disturbance)
    noise: MeasurementNoise = Field(default_factory=MeasurementNoise)
    initial: InitialState = Field(default_factory=InitialState)
    sim: SimSettings = Field(default_factory=SimSettings)
    faults: Faults = Field(default_factory=Faults)

    _core_checked: bool = PrivateAttr(default=False)

    @model_validator(mode="after")
    def _sections_agree(self) -> Scenario:
        problems = checks.cross_section_errors(
            controller=self.controller,
            disturbance=self.disturbance,
            initial=self.initial,
            sim=self.sim,
        )
        problems += per_wheel_errors(self.controller, self.robot, self.faults)
        if problems:
            raise ConfigError.combine(problems)
        return self

    # -- identity: the values only, not whether they were checked -----------

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        return self.__dict__ == other.__dict__

    def __hash__(self) -> int:
        return hash(tuple(self.__dict__.values()))

    def model_copy(
        self, *, update: Mapping[str, Any] | None = None, deep: bool = False
    ) -> Scenario:
        """A copy, with some sections replaced (not validated: see :meth:`validate`).

        Parameters
        ----------
        update : Mapping, optional
            Field name -> new value.
        deep : bool
            Copy deeply.

        Returns
        -------
        Scenario
            Not :attr:`core_checked` when anything was updated.
        """
        out = super().model_copy(update=update, deep=deep)
        if update:
            out._core_checked = False
        return out

    # -- construction -----------------------------------------------------

    @classmethod
    def from_dict(
        cls,
        raw: Mapping[str, Any],
        *,
        name: str | None = None,
        overrides: Sequence[str] = (),
        core_checks: bool = True,
        base_dir: str | Path | None = None,
    ) -> Scenario:
        """Validate a parsed scenario file and build the scenario.

        Parameters
        ----------
        raw : Mapping
            The TOML document as a mapping (sections are nested mappings).
        name : str, optional
            Name used when ``raw`` has no ``name`` key (default ``"custom"``).
        overrides : sequence of str
            ``section.key=value`` overrides, applied to ``raw`` first.
        core_checks : bool
            Also run the checks that need the model (an invertible B, an
            initial state inside the barrier bounds), then the native core's
            own checks when it is importable.
        base_dir : str or Path, optional
            Directory that relative file names (``initial.W``) are relative
            to; default the current directory.

        Returns
        -------
        Scenario

        Raises
        ------
        ConfigError
            Carrying every invalid section, key or value found.
        """
        from .overrides import apply_overrides

        doc = apply_overrides(raw, overrides)
        return build(doc, name=name, core_checks=core_checks, base_dir=base_dir)

    @classmethod
    def from_toml(
        cls,
        text: str,
        *,
        name: str | None = None,
        overrides: Sequence[str] = (),
        source: str = "<string>",
        core_checks: bool = True,
        base_dir: str | Path | None = None,
    ) -> Scenario:
        """Parse, validate and build a scenario from TOML text.

        Parameters
        ----------
        text : str
            The scenario file's content.
        name : str, optional
            Name used when the text has no ``name`` key (default ``"custom"``).
        overrides : sequence of str
            ``section.key=value`` overrides.
        source : str
            Where the text came from, for error messages.
        core_checks : bool
            Also run the model checks and the native core's checks (see
            :meth:`from_dict`).
        base_dir : str or Path, optional
            Directory that relative file names are relative to; default the
            current directory.

        Returns
        -------
        Scenario

        Raises
        ------
        ConfigError
            If the text is not valid TOML or any value is invalid.
        """
        from .toml import parse_toml

        raw = parse_toml(text, source)
        return cls.from_dict(
            raw, name=name, overrides=overrides, core_checks=core_checks, base_dir=base_dir
        )

    def with_values(self, changes: Mapping[str, Any]) -> Scenario:
        """A copy with some values changed, validated like a file.

        Parameters
        ----------
        changes : Mapping of str to Any
            Dotted path -> value, applied in order: ``{"controller.k1":
            (1.0, 1.0, 1.0), "plant.m": 9.5, "controller.compensation":
            "eq21", "description": "heavier"}``. Values are Python values
            (numbers, tuples or lists, strings, booleans; numpy scalars and
            arrays too) in the form a file has them (``"uniform"``,
            ``"zeros"``). Setting ``reference.type`` to another type starts
            that reference from its defaults (other ``reference.*`` changes
            of the same call still apply); a ``model.*`` change creates the
            ``[model]`` section from ``[plant]``.

        Returns
        -------
        Scenario
            A new, validated scenario (:attr:`core_checked` when the core is
            built).

        Raises
        ------
        ConfigError
            Carrying every problem: a malformed or unknown path, an invalid
            value (with the same messages as a file).
        """
        from .overrides import apply_changes, parse_path

        parsed = [(parse_path(path), value) for path, value in changes.items()]
        return Scenario.from_dict(apply_changes(self.to_dict(), parsed), name=self.name)

    def with_overrides(self, overrides: Sequence[str]) -> Scenario:
        """A copy with ``section.key=value`` overrides applied (TOML value syntax).

        Parameters
        ----------
        overrides : sequence of str
            E.g. ``["plant.m=9.5", "controller.compensation=eq21"]``.

        Returns
        -------
        Scenario
            A new, validated scenario; see :meth:`with_values`.

        Raises
        ------
        ConfigError
            If an override is malformed or gives an invalid value.
        """
        return Scenario.from_dict(self.to_dict(), name=self.name, overrides=overrides)

    @property
    def core_checked(self) -> bool:
        """Whether the model checks and the native core's check passed on this object."""
        return self._core_checked

    def validate(self) -> Scenario:  # type: ignore[override]
        """Check every value again (e.g. after :meth:`model_copy`), unless already checked.

        Returns
        -------
        Scenario
            ``self``, unchanged; :attr:`core_checked` afterwards when the core
            is built.

        Raises
        ------
        ConfigError
            Carrying every invalid value.
        """
        if not self._core_checked:
            again = Scenario.from_dict(self.to_dict(), name=self.name)
            self._core_checked = again._core_checked
        return self

    # -- views ------------------------------------------------------------

    @property
    def nominal_model(self) -> PlantParams:
        """The controller's model: ``model`` if set, else ``plant``."""
        return self.model if self.model is not None else self.plant

    @property
    def n_steps(self) -> int:
        """Number of controller periods, ``round(duration / dt)`` (half away from zero)."""
        return round_half_away(self.sim.duration / self.sim.dt)

    @property
    def has_disturbance_noise(self) -> bool:
        """Whether the disturbance has a noise part (any ``noise_std > 0``)."""
        return any(x > 0.0 for x in self.disturbance.noise_std)

    @property
    def has_measurement_noise(self) -> bool:
        """Whether the measurements are noisy (any ``q_std`` or ``V_std > 0``)."""
        return any(x > 0.0 for x in (*self.noise.q_std, *self.noise.V_std))

    def to_dict(self) -> dict[str, Any]:
        """The scenario as a TOML-shaped mapping (what a file would parse to).

        Returns
        -------
        dict
            Top-level ``name`` and ``description`` and one table per section;
            vectors are lists, ``rbf_centres`` is ``"uniform"`` and ``W`` is
            ``"zeros"`` when unset, and ``model`` is absent when it equals
            ``plant``.
        """
        out: dict[str, Any] = {"name": self.name, "description": self.description}
        for section in messages.SECTIONS:
            value = getattr(self, section)
            if value is not None:
                out[section] = file_table(value)
        return out

    def signals(self) -> dict[str, NDArray[np.float64]]:
        """The seeded noise signals of the run, generated by the core from ``sim.seed``.

        The core generates them while it runs; this tabulates the same
        samples, for a loop that runs in Python or for inspection.

        Returns
        -------
        dict of str to ndarray
            Only the signals the scenario has:
            ``"disturbance_noise"``, shape (n_steps + 1, 3), sample k at
            t = k dt (m/s^2, m/s^2, rad/s^2); ``"measurement_noise_q"`` and
            ``"measurement_noise_V"``, shape (n_steps + 1, 3) (m, m, rad and
            m/s, m/s, rad/s), row k added to what the controller reads at t_k.
            The same scenario always gives the same arrays, bit for bit, on
            every machine.
        """
        if not (self.has_disturbance_noise or self.has_measurement_noise):
            return {}
        return _noise.signals(self.to_config())

    def to_config(self) -> dict[str, Any]:
        """The configuration dictionary of the native core.

        Returns
        -------
        dict
            Sections ``plant``, ``model`` (``plant`` when unset),
            ``controller``, ``reference`` (in the core's form, see
            :mod:`omnictrl.references`), ``disturbance``, ``initial`` and
            ``sim`` with every key filled in; vectors are lists of floats and
            ``controller.rbf_centres`` is ``None`` for uniform centres. Only
            when the scenario has them: ``disturbance.noise``
            (``{"std", "bandwidth", "seed"}``), ``measurement_noise``
            (``{"q_std", "V_std", "seed"}``), from which the core generates
            the noise as it runs, and ``initial.W`` (3 lists of rbf_nodes
            floats).
        """
        config = self.base_config()
        if self.has_disturbance_noise:
            config["disturbance"]["noise"] = {
                "std": list(self.disturbance.noise_std),
                "bandwidth": self.disturbance.noise_bandwidth,
                "seed": self.sim.seed,
            }
        if self.has_measurement_noise:
            config["measurement_noise"] = {
                "q_std": list(self.noise.q_std),
                "V_std": list(self.noise.V_std),
                "seed": self.sim.seed,
            }
        return config

    def parameters(self) -> dict[str, Any]:
        """The core's configuration, small enough to display: :meth:`to_config`.

        Returns
        -------
        dict
            :meth:`to_config` (the noise is given by its parameters, which
            the core generates it from).
        """
        return self.to_config()

    def base_config(self) -> dict[str, Any]:
        """:meth:`to_config` without the noise."""
        initial = section_table(self.initial, "W")
        if self.initial.W is not None:
            initial["W"] = plain(self.initial.W)
        config: dict[str, Any] = {
            "plant": section_table(self.plant),
            "model": section_table(self.nominal_model),
            "controller": section_table(self.controller),
            "reference": self.reference.to_core(),
            "disturbance": section_table(self.disturbance, "noise_std", "noise_bandwidth"),
            "initial": initial,
            "sim": section_table(self.sim, "seed"),
        }
        robot = core_robot(self.robot)
        c = self.controller
        faults = core_faults(self.faults, seed=self.sim.seed, tau_min=c.tau_min, tau_max=c.tau_max)
        if robot is not None:
            config["robot"] = robot
        if faults is not None:
            config["faults"] = faults
        return config

    _base_config = base_config

    def to_toml(self, *, header: Sequence[str] = (), minimal: bool = False) -> str:
        """The resolved scenario as a commented TOML document.

        Every field is written with its value, unit and meaning (but a
        preset robot's custom wheel lists at their defaults), so the text
        can be saved, edited and loaded again; loading it gives a scenario
        equal to this one (numbers are written in their shortest exact form,
        initial RBF weights read from a file are written as values).

        Parameters
        ----------
        header : sequence of str
            Extra comment lines written first (without the ``#``).
        minimal : bool
            Write only what differs from the defaults (``[model]``: from
            ``[plant]``), as the built-in files have it; loading that text
            gives an equal scenario too.

        Returns
        -------
        str
            TOML text.
        """
        from .toml import scenario_toml

        return scenario_toml(self, header=header, minimal=minimal)


def build(
    doc: Mapping[str, Any],
    *,
    name: str | None = None,
    core_checks: bool = True,
    base_dir: str | Path | None = None,
) -> Scenario:
    """Validate a scenario document (overrides applied) and build the scenario.

    The ``[model]`` keys a document leaves out are those of ``[plant]``.
    Every error of the schema is reported at once; the checks that need the
    model and the native core's check follow when those pass.

    Parameters
    ----------
    doc : Mapping
        The document.
    name : str, optional
        Name used when ``doc`` has no ``name`` key (default ``"custom"``).
    core_checks : bool
        Also run the model checks and the native core's check.
    base_dir : str or Path, optional
        Directory that relative file names (``initial.W``) are relative to.

    Returns
    -------
    Scenario

    Raises
    ------
    ConfigError
    """
    if not isinstance(doc, Mapping):
        raise ConfigError(f"scenario: expected a table, got {shown(doc)}", "")
    full = dict(doc)
    full.setdefault("name", name or "custom")
    ignore: list[str] = []
    model, plant = full.get("model"), full.get("plant", {})
    if isinstance(model, Mapping) and isinstance(plant, Mapping):
        ignore = [f"model.{k}" for k in plant if k not in model]
        full["model"] = {**plant, **model}
    n = wheel_count_of(full.get("robot"))
    if n is not None and not MIN_WHEELS <= n <= MAX_WHEELS:
        # every per-wheel list would be the wrong length: the count is the one error
        xs = shown(full["robot"]["position_x"])
        raise ConfigError(
            f"robot.position_x = {xs}: a robot of {n} wheels: allowed range:"
            f' {MIN_WHEELS} to {MAX_WHEELS} wheels (robot.preset = "custom": one value per'
            " wheel in each of its lists)",
            "robot.position_x",
        )
    controller = full.get("controller", {})
    if n and isinstance(controller, Mapping):
        # per-wheel keys left out, or at their default, follow the robot's wheel count
        defaults = default_per_wheel(n)
        fitted = dict(controller)
        for key, default in defaults.items():
            value = fitted.get(key)
            at_default = isinstance(value, (list, tuple)) and all(v == default[0] for v in value)
            if value is None or (at_default and len(value) != n):
                fitted[key] = default
        full["controller"] = fitted
    context = {"base_dir": Path(base_dir) if base_dir is not None else None}
    try:
        scenario = Scenario.model_validate(full, context=context)
    except ValidationError as exc:
        raise messages.from_validation_error(exc, full, ignore=ignore) from None
    if core_checks:
        problems = checks.model_errors(scenario)
        if problems:
            raise ConfigError.combine(problems)
        scenario._core_checked = checks.core_validate(scenario.base_config())
    return scenario
