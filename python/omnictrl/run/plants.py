"""Where a run closes its loop: the :class:`Plant` a study takes.

A plant runs a validated scenario and returns its trajectory in the core's
columns (:class:`~omnictrl.run.simulate.SimResult`), says before anything
runs whether it can run a scenario at all, and says which of the study
faults (:data:`omnictrl.scenario.faults.FAULT_KINDS`) it takes. The
studies (:mod:`omnictrl.experiments`) only ever talk to this interface:
they never name a plant.

Two plants are in the package:

* :class:`RigidBodyPlant` (``"ideal"``): the rigid-body model of the native
  core, run by its simulator (:func:`~omnictrl.run.simulate.run_in_core`);
  the core can also stream its metrics without a log
  (:attr:`Plant.streams`);
* ``omnictrl.mujoco.MujocoPlant`` (``"mujoco"``): the roller-level MuJoCo
  robot, closed by the stepped loop of :mod:`omnictrl.run.loop`.

A plant object is a small frozen value: it is pickled with every task that
goes to a Dask worker.

Examples
--------
>>> plant = RigidBodyPlant()
>>> plant.name, plant.takes_fault("delay"), plant.takes_fault("slip")
('ideal', True, False)
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

from ..errors import ConfigError
from ..scenario.faults import FAULT_KINDS

if TYPE_CHECKING:
    from ..scenario import Scenario
    from .simulate import SimResult

__all__ = ["RIGID_BODY", "Plant", "RigidBodyPlant", "as_plant"]


class Plant(ABC):
    """A plant the controller's loop can close on, for one run or a study.

    Attributes
    ----------
    name : str
        Its short name, as ``--plant`` spells it (``"ideal"``, ``"mujoco"``);
        written into the studies' files and commands.
    description : str
        What it is, for a report's title (``"the MuJoCo robot"``).
    streams : bool
        Whether its runs are the native core's own simulation, whose metrics
        the core can stream without a log (and run several at once in its
        SIMD lanes, :func:`omnictrl.run.simulate.metrics_in_lanes`).
    faults : frozenset of str
        The study faults it takes (names of
        :data:`~omnictrl.scenario.faults.FAULT_KINDS`).
    """

    name: ClassVar[str]
    description: ClassVar[str]
    streams: ClassVar[bool] = False
    faults: ClassVar[frozenset[str]]

    def check(self, scenario: Scenario) -> None:
        """Refuse, before anything runs, a scenario this plant cannot run.

        Parameters
        ----------
        scenario : Scenario
            A validated scenario.

        Raises
        ------
        ConfigError
            Naming the field it cannot run (the default takes every scenario).
        """
        return None

    @abstractmethod
    def run(self, scenario: Scenario, *, repeat: int = 1) -> tuple[SimResult, float]:
        """Run a validated scenario on this plant.

        Parameters
        ----------
        scenario : Scenario
            A validated scenario.
        repeat : int, optional
            Runs to time (>= 1); a plant whose runs are costly may run once.

        Returns
        -------
        result : SimResult
            The trajectory, in the core's columns for the robot's wheels.
        wall_s : float
            Wall time of the fastest run, s.

        Raises
        ------
        ConfigError
            If the scenario asks for what this plant cannot do.
        """

    def takes_fault(self, name: str) -> bool:
        """Whether a study may inject the fault ``name`` on this plant.

        Parameters
        ----------
        name : str
            A fault of :data:`~omnictrl.scenario.faults.FAULT_KINDS`.

        Returns
        -------
        bool
        """
        return name in self.faults

    def fault_refusal(self, name: str) -> str:
        """Why this plant does not take the fault ``name`` (the end of a message)."""
        return f"the {self.name} plant does not take it"

    def check_fault(self, name: str) -> None:
        """Raise unless this plant takes the fault ``name``.

        Parameters
        ----------
        name : str
            A fault of :data:`~omnictrl.scenario.faults.FAULT_KINDS`.

        Raises
        ------
        ConfigError
            With field ``"faults"``, saying why.
        """
        if not self.takes_fault(name):
            raise ConfigError(f"faults {name!r}: {self.fault_refusal(name)}", "faults")


@dataclass(frozen=True)
class RigidBodyPlant(Plant):
    """The native core's rigid-body model (paper eq. 5), run by its simulator.

    It takes every study fault but the floor's slip (it has no floor), and
    the core streams its metrics when a study keeps no trajectory.

    Examples
    --------
    >>> RigidBodyPlant().fault_refusal("slip")
    'acts on the MuJoCo plant only (plant = mujoco)'
    """

    name: ClassVar[str] = "ideal"
    description: ClassVar[str] = "the ideal model"
    streams: ClassVar[bool] = True
    faults: ClassVar[frozenset[str]] = frozenset(
        name for name, kind in FAULT_KINDS.items() if not kind.mujoco
    )

    def run(self, scenario: Scenario, *, repeat: int = 1) -> tuple[SimResult, float]:
        """The scenario in the native core (:func:`~omnictrl.run.simulate.run_in_core`).

        Parameters
        ----------
        scenario : Scenario
            A validated scenario.
        repeat : int, optional
            Core calls (>= 1); the fastest gives the wall time.

        Returns
        -------
        result : SimResult
        wall_s : float
            Wall time of the fastest core call, s.
        """
        from .simulate import run_in_core

        return run_in_core(scenario, repeat=repeat)

    def fault_refusal(self, name: str) -> str:
        """Why the rigid-body plant does not take the fault ``name``."""
        return "acts on the MuJoCo plant only (plant = mujoco)"


#: The default plant of every study.
RIGID_BODY = RigidBodyPlant()


def as_plant(plant: Plant | None) -> Plant:
    """The plant a study runs on: ``plant``, or :data:`RIGID_BODY` for ``None``.

    Parameters
    ----------
    plant : Plant or None

    Returns
    -------
    Plant

    Raises
    ------
    ConfigError
        With field ``"plant"`` for anything but a :class:`Plant` (a plant's
        name, ``"mujoco"``, is the command line's: from Python give the
        object, ``omnictrl.mujoco.MujocoPlant()``).
    """
    if plant is None:
        return RIGID_BODY
    if not isinstance(plant, Plant):
        raise ConfigError(
            f"plant {plant!r}: allowed values: a Plant object, e.g. "
            "omnictrl.run.plants.RigidBodyPlant() or omnictrl.mujoco.MujocoPlant()",
            "plant",
        )
    return plant
