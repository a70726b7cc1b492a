"""Validation of the controller on a roller-level MuJoCo model of the robot.

Needs the optional dependency MuJoCo (``pip install "omnictrl[mujoco]"`` or
``pip install "mujoco>=3.1"``; Pillow for pictures). The main entry points:

* :func:`build_model`: MJCF text of the robot of a scenario's plant
  parameters, with its passive rollers, motors and sensors;
* :func:`run_mujoco`: a scenario closed on the MuJoCo robot, compared with
  the ideal plant, written out like ``omnictrl run`` plus pictures;
* :func:`identify`: least-squares identification of ``a1, a2, a3, B`` from
  MuJoCo data, against the corrected model's formulas;
* :class:`MujocoPlant`: the MuJoCo robot as the plant of a study
  (``omnictrl.compare(..., plant=MujocoPlant())``).

The stepped closed loop it runs (:func:`closed_loop`, :class:`IdealStepper`)
lives in :mod:`omnictrl.run.loop` and is re-exported here.

Importing this package does not import MuJoCo; the functions do.
"""

from __future__ import annotations

from ..run.loop import IdealStepper, closed_loop
from .gl import RenderingUnavailableError, gl_backend, import_mujoco, mujoco_available
from .identify import Identification, excitation, fit_coefficients, identify
from .loop_plant import MujocoPlant
from .model import (
    DRIVE_DIRECTIONS,
    ROLLER_SHAPES,
    ModelGeometry,
    ModelOptions,
    RollerDesign,
    build_model,
    model_geometry,
    plant_coefficients,
    roller_design,
    rolling_radius,
)
from .plant import MujocoRobot
from .run import MujocoResult, compare, run_mujoco

__all__ = [
    "DRIVE_DIRECTIONS",
    "ROLLER_SHAPES",
    "IdealStepper",
    "Identification",
    "ModelGeometry",
    "ModelOptions",
    "MujocoPlant",
    "MujocoResult",
    "MujocoRobot",
    "RenderingUnavailableError",
    "RollerDesign",
    "build_model",
    "closed_loop",
    "compare",
    "excitation",
    "fit_coefficients",
    "gl_backend",
    "identify",
    "import_mujoco",
    "model_geometry",
    "mujoco_available",
    "plant_coefficients",
    "roller_design",
    "rolling_radius",
    "run_mujoco",
]
