"""Access to the native core ``omnictrl._core`` for the package's own modules.

The model's maths (the coefficients and the input matrix of (5), the
barrier terms, the virtual control (18), the plant's RK4 step, the
reference, the log's columns and the paper's defaults) is computed by the
core only; the Python modules ask it through :func:`core` and turn its
``ConfigError`` into :class:`omnictrl.ConfigError` with
:func:`convert_error`. Importing this module never needs the core; calling
:func:`core` does.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from types import ModuleType
from typing import Any

from .errors import ConfigError

__all__ = ["call", "convert_error", "core", "core_error_type", "load_core"]


def load_core() -> ModuleType | None:
    """The native core module, or ``None`` if it is not built."""
    try:
        return importlib.import_module("omnictrl._core")
    except ImportError:
        return None


def core() -> ModuleType:
    """The native core module.

    Returns
    -------
    module
        ``omnictrl._core``.

    Raises
    ------
    ImportError
        If the core is not built.
    """
    module = load_core()
    if module is None:
        raise ImportError(
            "the native core omnictrl._core is not available; build the package"
            " (make develop, or pip install .)"
        )
    return module


def core_error_type(module: ModuleType) -> type[BaseException]:
    """The core's ``ConfigError`` class (``ValueError`` if it has none)."""
    error_type = getattr(module, "ConfigError", ValueError)
    return error_type if isinstance(error_type, type) else ValueError


def convert_error(exc: BaseException) -> ConfigError:
    """Turn the core's ``ConfigError`` (args ``(message, field)``) into ours.

    Parameters
    ----------
    exc : BaseException
        An ``omnictrl._core.ConfigError``.

    Returns
    -------
    ConfigError
        With the same message and field; the core's names of a custom
        robot's wheel fields (``robot.wheels.radius``) become the scenario
        file's keys (``robot.radius``).
    """
    args = exc.args
    message = str(args[0]) if args else str(exc)
    field_name = str(args[1]) if len(args) > 1 else ""
    if field_name == "robot.wheels":
        text = f"robot: these wheels cannot drive x, y and yaw: {message}"
        return ConfigError(text, "robot")
    if field_name in _WHEEL_FIELDS:
        key = _WHEEL_FIELDS[field_name]
        return ConfigError(f"{key}: {message} (the core counts wheels from 0)", key)
    return ConfigError(message, field_name)


#: The core's names of a custom robot's wheel fields -> the scenario file's keys.
_WHEEL_FIELDS = {
    "robot.wheels.position": "robot.position_x",
    "robot.wheels.direction": "robot.drive_angle_deg",
    "robot.wheels.radius": "robot.radius",
    "robot.wheels.roller_angle_deg": "robot.roller_angle_deg",
}


def call(name: str, *args: Any, **kwargs: Any) -> Any:
    """Call the core's function ``name``, its ``ConfigError`` raised as ours.

    Parameters
    ----------
    name : str
        A function of ``omnictrl._core`` (``"input_matrix"``, ...).
    *args, **kwargs
        Its arguments.

    Returns
    -------
    Any
        What the function returns.

    Raises
    ------
    ConfigError
        If the core refuses the arguments.
    ImportError
        If the core is not built.
    """
    module = core()
    function: Callable[..., Any] = getattr(module, name)
    try:
        return function(*args, **kwargs)
    except core_error_type(module) as exc:
        raise convert_error(exc) from None
