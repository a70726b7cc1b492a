"""The named controllers of a comparison: the paper's, its ablations, the baselines.

:data:`CONTROLLERS` is a registry of named controllers: the paper's
barrier-Lyapunov dynamic-surface controller (``"blf-dsc"``), its ablations
(each removes or replaces one block) and three textbook baselines. Each
entry is a set of ``[controller]`` settings, applied to a scenario as typed
changes (:meth:`ControllerSpec.changes`): every ablation sets the paper's
options (:data:`PAPER_OPTIONS`) with one of them changed, a baseline sets
``law``. Gains and the ablations' own parameters (``tau_f``, ``dtau_max``,
``beta2_max``, the baselines' ``ct_*``, ``smc_*``, ``cascade_*``) come from
the scenario, so ``--set controller.ct_kp=[9, 9, 9]`` retunes a baseline;
their defaults are the scenario schema's.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from ..errors import ConfigError
from ..scenario import ControllerParams, Scenario

__all__ = [
    "CONTROLLERS",
    "DEFAULT_CONTROLLERS",
    "PAPER_CROSS_EPS",
    "PAPER_OPTIONS",
    "ControllerSpec",
    "resolve_controllers",
]

#: Regularisation of the paper's literal cross term in the ``paper-cross``
#: ablation: small, so that its division by lambda2 shows (with the
#: scenario default 1e-6 the `paper` scenario does not fail).
PAPER_CROSS_EPS: float = 1e-12

#: The options of the paper's controller: every ablation starts from these
#: and changes one, so a scenario that selects another law or option does
#: not leak into the comparison.
PAPER_OPTIONS: Mapping[str, Any] = MappingProxyType(
    {
        "law": "blf-dsc",
        "surface": "levant",
        "lyapunov": "barrier",
        "rbf": True,
        "cross_term": "nonsingular",
        "compensation": "eq7",
    }
)


# --------------------------------------------------------------------------
# Registry
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class ControllerSpec:
    """A named controller: an edit of the core's configuration.

    Attributes
    ----------
    name : str
        Registry key, e.g. ``"blf-dsc"``.
    description : str
        One line: what the controller is, or which block the ablation
        removes.
    settings : Mapping
        The keys this controller sets in the ``controller`` section of the
        configuration (the values are written as given).
    kind : str
        ``"paper"``, ``"ablation"``, ``"variant"`` (the paper's law with an
        extension, e.g. the measurement front end) or ``"baseline"``.
    parameters : tuple of str
        Keys of the ``controller`` section this controller reads beyond the
        paper's controller (a baseline's gains, an ablation's own
        parameters), as the schema says (:meth:`ControllerParams.own_keys`);
        they come from the scenario (its defaults are the schema's) and are
        shown in the report.
    """

    name: str
    description: str
    settings: Mapping[str, Any] = field(default_factory=dict)
    kind: str = "ablation"
    parameters: tuple[str, ...] = ()

    def changes(self) -> dict[str, Any]:
        """The typed scenario changes that select this controller.

        Returns
        -------
        dict
            ``"controller.<key>"`` -> value for every key of :attr:`settings`
            (the experiment engine applies them to the base scenario).
        """
        return {f"controller.{key}": value for key, value in self.settings.items()}

    def effective_parameters(self, scenario: Scenario) -> dict[str, Any]:
        """The values of :attr:`parameters` this controller runs with on ``scenario``.

        Parameters
        ----------
        scenario : Scenario
            The base scenario (the gains come from it unless the spec sets them).

        Returns
        -------
        dict
            Key -> value.
        """
        controller = scenario.to_dict()["controller"]
        return {key: self.settings.get(key, controller.get(key)) for key in self.parameters}


def _paper_law(name: str, description: str, kind: str, **change: Any) -> ControllerSpec:
    settings = {**PAPER_OPTIONS, **change}
    return ControllerSpec(
        name=name,
        description=description,
        settings=settings,
        kind=kind,
        parameters=ControllerParams.own_keys(settings),
    )


def _ablation(name: str, description: str, **change: Any) -> ControllerSpec:
    return _paper_law(name, description, "ablation", **change)


def _variant(name: str, description: str, **change: Any) -> ControllerSpec:
    return _paper_law(name, description, "variant", **change)


def _baseline(name: str, description: str, law: str) -> ControllerSpec:
    settings = {"law": law}
    return ControllerSpec(
        name=name,
        description=description,
        settings=settings,
        kind="baseline",
        parameters=ControllerParams.own_keys(settings),
    )


#: The registry, in the order of the comparison tables.
CONTROLLERS: dict[str, ControllerSpec] = {
    s.name: s
    for s in (
        ControllerSpec(
            "blf-dsc",
            "the paper's controller: barrier Lyapunov backstepping, Levant dynamic "
            "surface, RBF network, eq. (7) auxiliary system",
            settings=dict(PAPER_OPTIONS),
            kind="paper",
        ),
        _ablation("no-rbf", "without the RBF network (W^T phi = 0)", rbf=False),
        _ablation(
            "no-aux", "without the auxiliary system (dtau = 0, beta stays 0)", compensation="off"
        ),
        _ablation(
            "eq21", "auxiliary system driven by dtau = sat(tau) - tau (eq. 21)", compensation="eq21"
        ),
        _ablation(
            "paper-cross",
            "the paper's literal cross term (lambda1 / lambda2) S e2, nearly unregularised",
            cross_term="paper",
            cross_eps=PAPER_CROSS_EPS,
        ),
        _ablation(
            "first-order-dsc",
            "first-order (Swaroop) surface filter instead of the Levant differentiator",
            surface="first-order",
        ),
        _ablation(
            "exact-derivative",
            "analytic alpha' from the nominal model and the reference acceleration",
            surface="exact",
        ),
        _ablation(
            "quadratic",
            "quadratic Lyapunov terms (plain adaptive backstepping) instead of the barrier",
            lyapunov="quadratic",
        ),
        _ablation(
            "limited-aux",
            "magnitude-limited auxiliary system: eq. (7) with |dtau| <= dtau_max, "
            "beta2 projected onto |beta2| <= beta2_max",
            compensation="limited",
        ),
        _variant(
            "blf-dsc-gate",
            "the paper's controller behind the front end's outlier gate (docs/frontend.md)",
            frontend_gate=True,
        ),
        _variant(
            "blf-dsc-observer",
            "the paper's controller with the front end's wheel-speed observer on encoder "
            "angles (docs/frontend.md)",
            frontend_observer=True,
        ),
        _variant(
            "blf-dsc-recovery",
            "the paper's controller whose bounds re-open when the measured error would leave "
            "them, then shrink back (docs/funnels.md)",
            recovery=True,
        ),
        _variant(
            "blf-dsc-guarded",
            "the paper's controller with the recovery, the outlier gate and the wheel-speed "
            "observer at once",
            recovery=True,
            frontend_gate=True,
            frontend_observer=True,
        ),
        _baseline(
            "computed-torque",
            "computed torque on the nominal model (PD on the pose error)",
            "computed-torque",
        ),
        _baseline(
            "sliding-mode",
            "sliding mode with a boundary layer, through the nominal model",
            "sliding-mode",
        ),
        _baseline(
            "cascade-pi",
            "pose P loop over per-wheel PI velocity loops (conditional integration)",
            "cascade-pi",
        ),
    )
}

#: What a comparison runs unless told: the paper's controller, its
#: ablations and the baselines, in table order (the variants, the same law
#: with an extension that acts only when something goes wrong, are chosen
#: by name).
DEFAULT_CONTROLLERS: tuple[str, ...] = tuple(
    name for name, spec in CONTROLLERS.items() if spec.kind != "variant"
)


def resolve_controllers(
    controllers: Iterable[str | ControllerSpec] | str | None,
) -> list[ControllerSpec]:
    """Look up controller names.

    Parameters
    ----------
    controllers : iterable of str or ControllerSpec, str, or None
        Names of the registry (a single string may hold several, separated
        by commas), specs, or ``None`` for :data:`DEFAULT_CONTROLLERS`.

    Returns
    -------
    list of ControllerSpec
        In the order given, duplicates removed.

    Raises
    ------
    ConfigError
        With field ``"controllers"``, naming every unknown controller with
        the nearest known name when there is one, and listing the known
        ones; or for an empty selection.
    """
    if controllers is None:
        return [CONTROLLERS[name] for name in DEFAULT_CONTROLLERS]
    items: list[str | ControllerSpec] = []
    for item in [controllers] if isinstance(controllers, str) else controllers:
        if isinstance(item, str):
            items.extend(part.strip() for part in item.split(","))
        else:
            items.append(item)
    specs: list[ControllerSpec] = []
    unknown: list[str] = []
    for item in items:
        if isinstance(item, ControllerSpec):
            spec: ControllerSpec | None = item
        elif item == "":
            continue
        else:
            spec = CONTROLLERS.get(item)
            if spec is None:
                unknown.append(item)
                continue
        assert spec is not None
        if all(spec.name != s.name for s in specs):
            specs.append(spec)
    if unknown:
        parts = []
        for u in unknown:
            near = difflib.get_close_matches(u.lower(), list(CONTROLLERS), n=1, cutoff=0.5)
            parts.append(f"{u!r} (did you mean {near[0]!r}?)" if near else repr(u))
        word = "controller" if len(unknown) == 1 else "controllers"
        raise ConfigError(
            f"controllers: unknown {word} {', '.join(parts)}; known: {', '.join(CONTROLLERS)}",
            "controllers",
        )
    if not specs:
        raise ConfigError(
            f"controllers: no controller selected; known: {', '.join(CONTROLLERS)}",
            "controllers",
        )
    return specs
