"""A section's values as plain tables: the form of a parsed file and of the core's config."""

from __future__ import annotations

from typing import Any

from . import messages
from .fields import UNIFORM, ZEROS, plain
from .sections import Section

__all__ = ["file_table", "plain", "section_table"]


def section_table(section: Section, *skip: str) -> dict[str, Any]:
    """A section's values by key, vectors as lists (``None`` stays ``None``)."""
    return {k: plain(getattr(section, k)) for k in type(section).model_fields if k not in skip}


def file_table(section: Section) -> dict[str, Any]:
    """A section as a file has it: unset centres and weights as ``"uniform"``, ``"zeros"``."""
    out = section_table(section)
    for key, spec in messages.specs(type(section)).items():
        if out[key] is None and spec.kind == "centres":
            out[key] = UNIFORM
        elif out[key] is None and spec.kind == "weights":
            out[key] = ZEROS
    return out
