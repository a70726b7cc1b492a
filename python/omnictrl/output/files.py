"""Writing a command's output directory: all of it, or nothing.

Every command that writes files (``omnictrl run``, ``compare``,
``montecarlo``) builds its outputs in a fresh temporary directory next to
the destination and moves it into place at the end, so an error leaves the
destination untouched and no partial output behind.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

__all__ = ["add_output_arguments", "check_out_dir", "jsonable", "write_atomically", "write_json"]


def add_output_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--out DIR`` (required) and ``--force`` to a subcommand.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser; ``args.out`` (Path) and ``args.force`` are then set.
    """
    parser.add_argument(
        "--out", "-o", required=True, type=Path, metavar="DIR", help="output directory"
    )
    parser.add_argument(
        "--force", action="store_true", help="replace DIR if it exists and is not empty"
    )


def check_out_dir(out: Path, *, force: bool) -> str | None:
    """Why ``out`` cannot be written (``None`` if it can).

    Parameters
    ----------
    out : Path
        The destination directory.
    force : bool
        Whether an existing, non-empty directory may be replaced.

    Returns
    -------
    str or None
        A message naming the problem, for the command to print.
    """
    if out.exists() or out.is_symlink():
        if not out.is_dir():
            return f"--out {out}: exists and is not a directory"
        if any(out.iterdir()) and not force:
            return f"--out {out}: directory exists and is not empty (use --force to replace it)"
    return None


def write_atomically(out: Path, write: Callable[[Path], None]) -> None:
    """Run ``write(tmp)`` in a fresh directory next to ``out``, then move it to ``out``.

    Parameters
    ----------
    out : Path
        The destination directory; replaced if it exists.
    write : callable
        Writes every output file into the directory it is given.

    Notes
    -----
    On any failure the temporary directory, and any parent directory this
    call created, is removed: ``out`` is either complete or untouched.
    """
    out = out.absolute()
    created: list[Path] = []
    parent = out.parent
    while not parent.exists():
        created.append(parent)
        parent = parent.parent
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp: Path | None = None
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
        tmp.chmod(0o777 & ~_umask())  # mkdtemp makes it private; the result should not be
        write(tmp)
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".old", dir=out.parent))
            os.replace(out, old / out.name)
            os.replace(tmp, out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, out)
        tmp = None
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
            for directory in created:  # innermost first
                try:
                    directory.rmdir()
                except OSError:
                    break


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def jsonable(value: Any) -> Any:
    """Plain JSON types for ``value`` (numpy scalars and arrays; NaN and inf -> null).

    Parameters
    ----------
    value : Any
        Nested mappings, sequences, numpy values, paths and scalars.

    Returns
    -------
    Any
        The same structure with only dict, list, str, int, float, bool, None.
    """
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if hasattr(value, "tolist"):  # numpy scalar or array
        return jsonable(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value


def write_json(path: Path, value: Any) -> None:
    """Write ``value`` as indented JSON (see :func:`jsonable`).

    Parameters
    ----------
    path : Path
        The file to write.
    value : Any
        What to write.
    """
    text = json.dumps(jsonable(value), indent=2, allow_nan=False)
    path.write_text(text + "\n", encoding="utf-8")
