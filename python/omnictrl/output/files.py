"""Output folders: written whole or not at all, and never over a user's files.

Every command that writes files (``omnictrl run``, ``compare``,
``montecarlo``, ``sweep``) goes through :func:`write_output`:

* the files are built in a fresh hidden folder next to the destination and
  moved into place at the end, so an error or an interrupt (Ctrl-C) leaves
  the destination as it was and nothing else behind;
* every folder written gets a marker file, :data:`MARKER`, listing the files
  written into it. An existing, non-empty destination is replaced only when
  the caller allows it (``force``) **and** the folder carries a marker
  **and** it holds nothing but the files that marker lists: a folder of the
  user's own, the current folder, a home folder, a folder above either, the
  file-system root, or one holding an input of the run is never replaced,
  with or without ``force``;
* an operating-system error becomes an :class:`OutputError` of one line that
  names the destination and the reason (never a temporary path).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "FIGURE_DPI",
    "MARKER",
    "OutputError",
    "check_destination",
    "jsonable",
    "save_figures",
    "write_json",
    "write_output",
    "write_table",
]

#: Name of the marker file in every folder omnictrl writes.
MARKER = ".omnictrl-output.json"


class OutputError(Exception):
    """An output folder that cannot or must not be written.

    Attributes
    ----------
    path : Path
        The destination folder, as the caller named it.
    reason : str
        Why, in a few words (no temporary path, no traceback).
    """

    def __init__(self, path: Path, reason: str) -> None:
        super().__init__(f"{path}: {reason}")
        self.path = path
        self.reason = reason


def _protected(out: Path) -> str | None:
    """Why ``out`` (absolute, resolved) may never be replaced, if it may not."""
    cwd = Path.cwd().resolve()
    home = Path.home().resolve()
    if out == Path(out.anchor):
        return "is the root of the file system"
    if out == cwd or out in cwd.parents:
        return "is the current folder or a folder above it"
    if out == home or out in home.parents:
        return "is a home folder or a folder above it"
    return None


def _listed_files(out: Path) -> set[str] | None:
    """The files the marker of ``out`` lists, or ``None`` if it has no valid marker."""
    marker = out / MARKER
    try:
        data = json.loads(marker.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    files = data.get("files") if isinstance(data, dict) else None
    if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        return None
    return {*files, MARKER}


def _relative_files(out: Path) -> set[str]:
    """Every file and folder below ``out``, as paths relative to it."""
    return {p.relative_to(out).as_posix() for p in out.rglob("*")}


def check_destination(out: Path, *, force: bool, inputs: Iterable[Path] = ()) -> None:
    """Check that ``out`` can be written: raise :class:`OutputError` if not.

    Parameters
    ----------
    out : Path
        The destination folder.
    force : bool
        Whether a non-empty folder that omnictrl wrote may be replaced.
    inputs : iterable of Path, optional
        Files the run reads (its scenario file, weight files): a folder that
        holds one is never replaced.

    Raises
    ------
    OutputError
        If ``out`` is empty (``""``), exists and is not a folder, or is a
        non-empty folder that may not be replaced (with the reason).
    """
    if str(out) == "" or str(out).strip() == "":
        raise OutputError(out, "an empty path is not an output folder")
    if not (out.exists() or out.is_symlink()):
        return
    if out.is_symlink() or not out.is_dir():
        raise OutputError(out, "exists and is not a folder")
    resolved = out.resolve()
    try:
        empty = not any(resolved.iterdir())
    except OSError as exc:
        raise OutputError(out, exc.strerror or str(exc)) from None
    if empty:
        return
    if not force:
        raise OutputError(
            out, "folder exists and is not empty (--force replaces one that omnictrl wrote)"
        )
    why = _protected(resolved)
    if why is not None:
        raise OutputError(out, f"{why}; it is never replaced")
    for item in inputs:
        path = Path(item).resolve()
        if path == resolved or resolved in path.parents:
            raise OutputError(out, f"holds an input of this run ({item}); it is never replaced")
    listed = _listed_files(resolved)
    if listed is None:
        raise OutputError(out, "was not written by omnictrl (no marker file); it is never replaced")
    foreign = sorted(
        f for f in _relative_files(resolved) if f not in listed and f.split("/")[0] not in listed
    )
    if foreign:
        shown = ", ".join(foreign[:3]) + (" …" if len(foreign) > 3 else "")
        raise OutputError(
            out, f"holds files omnictrl did not write ({shown}); it is never replaced"
        )


def write_output(
    out: Path,
    write: Callable[[Path], None],
    *,
    force: bool = False,
    inputs: Iterable[Path] = (),
    command: str = "omnictrl",
) -> None:
    """Run ``write(tmp)`` in a fresh folder next to ``out``, then move it to ``out``.

    Parameters
    ----------
    out : Path
        The destination folder.
    write : callable
        Writes every output file into the folder it is given.
    force : bool, optional
        Replace ``out`` if it is a non-empty folder that omnictrl wrote
        (see :func:`check_destination`).
    inputs : iterable of Path, optional
        Files the run reads; a folder holding one is never replaced.
    command : str, optional
        The command recorded in the marker file.

    Raises
    ------
    OutputError
        If ``out`` may not be written, or the operating system refuses
        (one line naming ``out`` and the reason).

    Notes
    -----
    On any failure, and on ``KeyboardInterrupt``, the temporary folder and
    any parent folder this call created are removed before the exception
    propagates: ``out`` is either complete or as it was.
    """
    inputs = tuple(inputs)
    check_destination(out, force=force, inputs=inputs)
    target = out.absolute()
    created: list[Path] = []
    parent = target.parent
    while not parent.exists():
        created.append(parent)
        parent = parent.parent
    tmp: Path | None = None
    old: Path | None = None
    done = False
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
        tmp.chmod(0o777 & ~_umask())  # mkdtemp makes it private; the result should not be
        write(tmp)
        _write_marker(tmp, command=command)
        if target.exists():
            check_destination(out, force=force, inputs=inputs)  # still true after the run?
            old = Path(
                tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent)
            )
            os.replace(target, old / target.name)
            try:
                os.replace(tmp, target)
            except BaseException:
                os.replace(old / target.name, target)  # put the previous folder back
                raise
        else:
            os.replace(tmp, target)
        tmp = None
        done = True
    except OSError as exc:
        raise OutputError(out, exc.strerror or type(exc).__name__) from None
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        if not done:
            for directory in created:  # innermost first
                try:
                    directory.rmdir()
                except OSError:
                    break


def _write_marker(folder: Path, *, command: str) -> None:
    from .._version import __version__

    files = sorted(_relative_files(folder))
    marker = {"written_by": command, "version": __version__, "files": files}
    (folder / MARKER).write_text(json.dumps(marker, indent=2) + "\n", encoding="utf-8")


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


def write_table(frame: pd.DataFrame, folder: Path, stem: str) -> None:
    """Write a results table as ``stem.csv`` and ``stem.parquet`` in ``folder``.

    Parameters
    ----------
    frame : pandas.DataFrame
        The table.
    folder : Path
        An existing folder.
    stem : str
        The file name without its extension.
    """
    frame.to_csv(folder / f"{stem}.csv", index=False)
    frame.to_parquet(folder / f"{stem}.parquet", index=False)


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


#: Resolution of the figures a study writes, dots per inch.
FIGURE_DPI = 110


def save_figures(folder: Path, makers: Mapping[str, Callable[[], Any]]) -> dict[str, Path]:
    """Draw each figure and save it as ``folder/<stem>.png``.

    Parameters
    ----------
    folder : Path
        Where to write.
    makers : Mapping of str to callable
        Stem -> a function returning a matplotlib figure.

    Returns
    -------
    dict of str to Path
        Stem -> the file written, in the order given (what a report page shows).
    """
    files = {}
    for stem, make in makers.items():
        files[stem] = folder / f"{stem}.png"
        make().savefig(files[stem], dpi=FIGURE_DPI)
    return files
