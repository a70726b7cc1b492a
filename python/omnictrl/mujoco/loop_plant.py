"""The MuJoCo robot as a :class:`~omnictrl.run.plants.Plant` of the studies.

:class:`MujocoPlant` closes each run of a study on the roller-level MuJoCo
robot (:func:`~omnictrl.mujoco.run.simulate_mujoco`: the stepped loop of
:mod:`omnictrl.run.loop` around :class:`~omnictrl.mujoco.plant.MujocoRobot`),
with its model options; it takes the failing wheel and the floor's slip
(:data:`~omnictrl.mujoco.run.LOOP_FAULTS`).

Examples
--------
>>> from omnictrl.mujoco import MujocoPlant
>>> plant = MujocoPlant()
>>> plant.name, plant.takes_fault("slip"), plant.takes_fault("delay")
('mujoco', True, False)
>>> import omnictrl
>>> result = omnictrl.compare("paper", ["blf-dsc"], plant=plant)  # doctest: +SKIP
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ..run.plants import Plant
from .model import ModelOptions
from .run import LOOP_FAULTS, check_runnable, simulate_mujoco

if TYPE_CHECKING:
    from ..run.simulate import SimResult
    from ..scenario import Scenario

__all__ = ["MujocoPlant"]


@dataclass(frozen=True)
class MujocoPlant(Plant):
    """The roller-level MuJoCo robot of each scenario (needs the ``mujoco`` extra).

    Parameters
    ----------
    options : ModelOptions, optional
        The MuJoCo model's options (default :class:`ModelOptions()`).
    settle_time : float, optional
        Time the robot settles on its wheels before each run, s.
    """

    name: ClassVar[str] = "mujoco"
    description: ClassVar[str] = "the MuJoCo robot"
    faults: ClassVar[frozenset[str]] = frozenset(LOOP_FAULTS)

    options: ModelOptions = field(default_factory=ModelOptions)
    settle_time: float = 0.3

    def check(self, scenario: Scenario) -> None:
        """Refuse what the MuJoCo loop cannot run (:func:`~omnictrl.mujoco.run.check_runnable`).

        Parameters
        ----------
        scenario : Scenario
            A validated scenario.

        Raises
        ------
        ConfigError
            For initial RBF weights, a period that is not a whole number of
            MuJoCo steps, torque limits that are not one per wheel, or a
            fault the loop does not take.
        """
        check_runnable(scenario.to_config(), self.options)

    def run(self, scenario: Scenario, *, repeat: int = 1) -> tuple[SimResult, float]:
        """The scenario closed on the MuJoCo robot, once (the physics is in the timing).

        Parameters
        ----------
        scenario : Scenario
            A validated scenario.
        repeat : int, optional
            Ignored: one run, whose wall time includes MuJoCo's steps.

        Returns
        -------
        result : SimResult
            The trajectory in the core's columns; its ``info`` has
            ``n_steps``, ``dt``, ``wheels``, ``first_violation_t``,
            ``first_invalid_t`` and ``wall_time_s``.
        wall_s : float
            Wall time of the run, s.

        Raises
        ------
        ConfigError
            What :meth:`check` refuses.
        ImportError
            If MuJoCo is not installed.
        """
        from ..run.simulate import SimResult

        config = scenario.to_config()
        start = time.perf_counter()
        data, columns, info = simulate_mujoco(
            config, options=self.options, settle_time=self.settle_time
        )
        wall = time.perf_counter() - start
        result = SimResult(
            data=np.asarray(data, dtype=np.float64),
            columns=tuple(columns),
            params=config,
            name=scenario.name,
            info=dict(info),
        )
        return result, wall

    def fault_refusal(self, name: str) -> str:
        """Why the MuJoCo plant does not take the fault ``name``."""
        return "the MuJoCo plant takes the wheel and slip faults only"
