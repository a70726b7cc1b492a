"""Exceptions raised by omnictrl."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

__all__ = ["ConfigError"]


class ConfigError(ValueError):
    """An invalid scenario or configuration value.

    Raised before anything runs, by the scenario loader (schema, types and
    ranges) and by the native core (checks that need the model, such as a
    singular input matrix or an initial state outside the barrier bounds).

    Parameters
    ----------
    message : str
        Human-readable explanation. It starts with the field, shows the value
        given and the allowed range or values, e.g.
        ``"plant.m = -1: allowed range: > 0 and finite"``.
    field : str, optional
        Dotted name of the offending field, e.g. ``"plant.m"`` or
        ``"controller.k1"``; a bare section name (``"plant"``) for a problem
        with a whole section; ``""`` when no single field is to blame (a file
        that is not valid TOML, for example).
    location : str, optional
        Where exactly: the field, or one element of it
        (``"controller.k1[1]"``); default ``field``.

    Attributes
    ----------
    message : str
        The explanation, as passed.
    field : str
        The offending field, as passed; for an error carrying several, the
        first one's.
    location : str
        The field or the element of it at fault.
    errors : tuple of ConfigError
        Every error this one stands for (see :meth:`combine`): ``(self,)``
        for a single error. A scenario reports every error of a file at once;
        ``str()`` then lists their messages, one per line.

    Examples
    --------
    >>> err = ConfigError("plant.m = -1: allowed range: > 0 and finite", "plant.m")
    >>> err.field
    'plant.m'
    >>> str(err)
    'plant.m = -1: allowed range: > 0 and finite'
    """

    message: str
    field: str
    location: str
    errors: tuple[ConfigError, ...]

    def __init__(self, message: str, field: str = "", *, location: str | None = None) -> None:
        super().__init__(message, field)
        self.message = message
        self.field = field
        self.location = field if location is None else location
        self.errors = (self,)

    @classmethod
    def combine(cls, errors: Sequence[ConfigError]) -> ConfigError:
        """One error carrying several, e.g. every error of one scenario file.

        Parameters
        ----------
        errors : sequence of ConfigError
            At least one; an error that itself carries several contributes
            each of them.

        Returns
        -------
        ConfigError
            ``errors[0]`` itself when there is only one. Otherwise a new
            error whose :attr:`errors` are all of them, whose :attr:`field`
            and :attr:`location` are the first one's and whose message lists
            the messages one per line.
        """
        flat: list[ConfigError] = []
        for err in errors:
            flat.extend(err.errors)
        if not flat:
            raise ValueError("ConfigError.combine needs at least one error")
        if len(flat) == 1:
            return flat[0]
        first = flat[0]
        out = cls("\n".join(e.message for e in flat), first.field, location=first.location)
        out.errors = tuple(flat)
        return out

    def __reduce__(self) -> tuple[Any, ...]:
        parts = [(e.message, e.field, e.location) for e in self.errors] if self.errors[1:] else []
        return (_rebuild, (self.message, self.field, self.location, parts))

    def __str__(self) -> str:
        return self.message

    def __repr__(self) -> str:
        if len(self.errors) > 1:
            return f"ConfigError({len(self.errors)} errors, first field={self.field!r})"
        return f"ConfigError({self.message!r}, field={self.field!r})"


def _rebuild(
    message: str, field: str, location: str, parts: list[tuple[str, str, str]]
) -> ConfigError:
    """Unpickle a :class:`ConfigError` (with all the errors it carries)."""
    if parts:
        return ConfigError.combine([ConfigError(m, f, location=loc) for m, f, loc in parts])
    return ConfigError(message, field, location=location)
