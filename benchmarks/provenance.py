"""Where a benchmark's figures come from: date, machine, commit; generated blocks.

Shared by the benchmark scripts and ``benchmarks/report.py`` so that every
figure the repository shows carries the same header, written once here:

* :func:`provenance` collects the date (UTC), the machine (CPU model from
  ``/proc/cpuinfo``, logical CPUs, OS and kernel, Python and rustc versions)
  and the git commit (short hash, and whether the tree has uncommitted
  changes);
* :func:`header_lines` renders it as Markdown;
* :func:`write_json` writes a script's figures, with its provenance, to
  ``target/bench/<name>.json`` (or a given path);
* :func:`replace_block` rewrites the text between a pair of marker comments
  (``<!-- BEGIN GENERATED name ... -->`` and ``<!-- END GENERATED name -->``)
  in a Markdown file, and :func:`record_block` puts a script's printed output
  there, headed by its provenance;
* :class:`Tee` copies what a script prints into a string as well.

Nothing here times anything.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import io
import json
import os
import platform
import re
import shlex
import subprocess
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any, TextIO

#: The repository's root (this file is ``benchmarks/provenance.py``).
ROOT = Path(__file__).resolve().parent.parent

#: Where the scripts write their machine-readable figures.
BENCH_DIR = ROOT / "target" / "bench"

#: Files the benchmarks rewrite. Changes to them are not "uncommitted
#: changes" of the measured code: a run that records its block in
#: ``benchmarks/README.md`` would otherwise mark every later run as dirty.
GENERATED_FILES = ("README.md", "benchmarks/README.md", "benchmarks/results.md")

_BEGIN = "<!-- BEGIN GENERATED {name}"
_END = "<!-- END GENERATED {name} -->"


def _run(command: Sequence[str], cwd: Path) -> str | None:
    """Stripped standard output of a command, or None when it fails or is missing."""
    try:
        done = subprocess.run(
            list(command), cwd=cwd, capture_output=True, text=True, check=True, timeout=30
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip()


def cpu_model(cpuinfo: Path = Path("/proc/cpuinfo")) -> str:
    """The CPU's model name.

    Parameters
    ----------
    cpuinfo : Path, optional
        The file to read (Linux's ``/proc/cpuinfo``).

    Returns
    -------
    str
        Its first ``model name`` (x86) or ``Model`` / ``CPU part`` line (Arm),
        else :func:`platform.processor`, else ``"unknown CPU"``.
    """
    try:
        text = cpuinfo.read_text(encoding="utf-8", errors="replace")
    except OSError:
        text = ""
    for key in ("model name", "Model", "CPU part"):
        for line in text.splitlines():
            name, sep, value = line.partition(":")
            if sep and name.strip() == key and value.strip():
                return value.strip()
    return platform.processor() or "unknown CPU"


def os_name(os_release: Path = Path("/etc/os-release")) -> str:
    """The operating system, its distribution and kernel, e.g. ``Linux 6.1 (Debian 12)``.

    Parameters
    ----------
    os_release : Path, optional
        The distribution's description (``PRETTY_NAME``), if there is one.

    Returns
    -------
    str
    """
    name = f"{platform.system()} {platform.release()}"
    try:
        for line in os_release.read_text(encoding="utf-8").splitlines():
            if line.startswith("PRETTY_NAME="):
                return f"{name} ({line.split('=', 1)[1].strip().strip(chr(34))})"
    except OSError:
        pass
    return name


def machine() -> dict[str, Any]:
    """The machine a benchmark runs on.

    Returns
    -------
    dict
        ``cpu`` (model), ``cpus`` (logical CPUs), ``arch``, ``os`` (system,
        kernel, distribution), ``python`` and ``rustc`` (``None`` when rustc
        is not on the path).
    """
    return {
        "cpu": cpu_model(),
        "cpus": os.cpu_count() or 1,
        "arch": platform.machine(),
        "os": os_name(),
        "python": platform.python_version(),
        "rustc": _run(["rustc", "-V"], ROOT),
    }


def commit(root: Path = ROOT) -> dict[str, Any]:
    """The git commit of the working tree.

    Parameters
    ----------
    root : Path, optional
        A directory of the repository.

    Returns
    -------
    dict
        ``hash`` (short; ``None`` outside a git checkout) and ``dirty``
        (tracked or untracked changes outside :data:`GENERATED_FILES`;
        ``None`` when ``git status`` fails).
    """
    short = _run(["git", "rev-parse", "--short", "HEAD"], root)
    if not short:
        return {"hash": None, "dirty": False}
    exclude = [f":(exclude,top){path}" for path in GENERATED_FILES]
    status = _run(["git", "status", "--porcelain", "--", ":(top)", *exclude], root)
    return {"hash": short, "dirty": None if status is None else bool(status)}


def provenance(command: Sequence[str] | None = None) -> dict[str, Any]:
    """Date, machine and commit of a run.

    Parameters
    ----------
    command : sequence of str, optional
        The command that measures (default: this process's ``python`` and
        arguments, the script's path relative to the repository).

    Returns
    -------
    dict
        ``date`` (UTC, ISO 8601, to the second), ``command``, ``machine``
        (:func:`machine`) and ``commit`` (:func:`commit`).
    """
    if command is None:
        command = ["python", _relative(sys.argv[0]), *sys.argv[1:]]
    now = _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0)
    return {
        "date": now.isoformat().replace("+00:00", "Z"),
        "command": shlex.join(command),
        "machine": machine(),
        "commit": commit(),
    }


def _relative(path: str) -> str:
    """A path relative to the repository's root when it is inside it."""
    try:
        return str(Path(path).resolve().relative_to(ROOT))
    except ValueError:
        return path


def describe_commit(info: Mapping[str, Any]) -> str:
    """The commit as the header shows it.

    Parameters
    ----------
    info : mapping
        A :func:`commit` record.

    Returns
    -------
    str
        ``abc1234``, ``abc1234 + uncommitted changes``, the hash with the
        tree's state unknown, or ``unknown (not a git checkout)``.
    """
    if not info.get("hash"):
        return "unknown (not a git checkout)"
    if info.get("dirty") is None:
        return f"{info['hash']} (whether the tree had uncommitted changes: unknown)"
    return f"{info['hash']}" + (" + uncommitted changes" if info["dirty"] else "")


def describe_machine(info: Mapping[str, Any]) -> str:
    """One line: CPU model, logical CPUs, architecture and OS."""
    return f"{info['cpu']}, {info['cpus']} logical CPUs, {info['arch']}, {info['os']}"


def describe_toolchain(info: Mapping[str, Any]) -> str:
    """One line: the Python and rustc versions."""
    return f"Python {info['python']}, {info['rustc'] or 'rustc not found'}"


def header_lines(prov: Mapping[str, Any], *, generator: str) -> list[str]:
    """The Markdown header of generated figures.

    Parameters
    ----------
    prov : mapping
        A :func:`provenance` record.
    generator : str
        What writes the figures (e.g. ``make bench``), for the "do not edit"
        line.

    Returns
    -------
    list of str
        Lines without newlines: the generator, the date, the machine, the
        toolchain, the commit and the command.
    """
    return [
        f"*Generated by `{generator}`; do not edit.*",
        "",
        f"- date: {prov['date']}",
        f"- machine: {describe_machine(prov['machine'])}",
        f"- toolchain: {describe_toolchain(prov['machine'])}",
        f"- commit: {describe_commit(prov['commit'])}",
        f"- command: `{prov['command']}`",
    ]


def write_json(name: str, data: Mapping[str, Any], path: Path | None = None) -> Path:
    """Write a script's figures with its provenance.

    Parameters
    ----------
    name : str
        The benchmark's name: the default file is ``target/bench/<name>.json``.
    data : mapping
        The figures (JSON-serialisable). A ``provenance`` key is added when
        missing.
    path : Path, optional
        Another file to write.

    Returns
    -------
    Path
        The file written.
    """
    record = dict(data)
    record.setdefault("provenance", provenance())
    target = path if path is not None else BENCH_DIR / f"{name}.json"
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    return target


def _markers(name: str) -> tuple[str, str]:
    if not re.fullmatch(r"[a-z0-9_-]+", name):
        raise ValueError(f"block name {name!r}: lower-case letters, digits, _ and - only")
    return _BEGIN.format(name=name), _END.format(name=name)


def begin_marker(name: str, source: str) -> str:
    """The opening marker comment of block ``name``, naming what rewrites it."""
    return f"{_markers(name)[0]}: written by {source}; do not edit -->"


def end_marker(name: str) -> str:
    """The closing marker comment of block ``name``."""
    return _markers(name)[1]


def _locate(text: str, name: str) -> tuple[int, int, int]:
    """Offsets of block ``name``: its opening marker, the end of it, its closing marker.

    Raises
    ------
    ValueError
        When the block is missing, unclosed or present more than once.
    """
    begin, end = _markers(name)
    starts = [m.start() for m in re.finditer(re.escape(begin) + r"[ :]", text)]
    if len(starts) != 1:
        raise ValueError(f"{len(starts)} opening markers of block {name!r} (want 1)")
    open_end = text.index("-->", starts[0]) + len("-->")
    close = text.find(end, open_end)
    if close < 0 or text.count(end) != 1:
        raise ValueError(f"block {name!r}: want exactly one closing marker after the opening one")
    return starts[0], open_end, close


def block_body(text: str, name: str) -> str:
    """The text between the markers of block ``name``.

    Raises
    ------
    ValueError
        When the block is missing, unclosed or present more than once.
    """
    _, open_end, close = _locate(text, name)
    return text[open_end:close]


def replace_block(path: Path, name: str, body: str, *, source: str) -> bool:
    """Rewrite the text between the markers of block ``name`` in ``path``.

    Parameters
    ----------
    path : Path
        A Markdown file holding the markers.
    name : str
        The block's name.
    body : str
        Its new content (Markdown; surrounded by blank lines in the file).
    source : str
        What rewrites it, written into the opening marker.

    Returns
    -------
    bool
        Whether the file changed.

    Raises
    ------
    ValueError
        When the markers are missing or repeated (the file is left alone).
    """
    text = path.read_text(encoding="utf-8")
    start, _, close = _locate(text, name)
    new = f"{text[:start]}{begin_marker(name, source)}\n\n{body.strip()}\n\n{text[close:]}"
    if new == text:
        return False
    path.write_text(new, encoding="utf-8")
    return True


def record_block(
    path: Path,
    name: str,
    output: str,
    prov: Mapping[str, Any],
    *,
    source: str,
    markdown: bool = False,
) -> bool:
    """Put a script's printed output into block ``name`` of ``path``, headed by its provenance.

    Parameters
    ----------
    path : Path
        The Markdown file (e.g. ``benchmarks/README.md``).
    name : str
        The block's name.
    output : str
        What the script printed.
    prov : mapping
        Its :func:`provenance`.
    source : str
        The script, for the header and the marker.
    markdown : bool, optional
        The output is Markdown (tables): put it in as it is, not in a
        ``text`` code block.

    Returns
    -------
    bool
        Whether the file changed.
    """
    lines = header_lines(prov, generator=source)
    shown = [_paragraphs(output.rstrip())] if markdown else ["```text", output.rstrip(), "```"]
    body = "\n".join([*lines, "", *shown])
    return replace_block(path, name, body, source=source)


def _paragraphs(markdown: str) -> str:
    """Printed Markdown with each line of plain text a paragraph of its own.

    A script prints one statement per line; Markdown would run consecutive
    lines into one paragraph. Table rows are kept together.
    """
    out: list[str] = []
    for line in markdown.splitlines():
        prev = out[-1] if out else ""
        if line.strip() and prev.strip() and not (line.startswith("|") and prev.startswith("|")):
            out.append("")
        out.append(line)
    return "\n".join(out)


class Tee(io.TextIOBase):
    """Copy what is written to a stream (``sys.stdout`` by default) into a buffer.

    Use as a context manager; :meth:`getvalue` returns what was written.
    """

    def __init__(self, stream: TextIO | None = None) -> None:
        self._stream = stream
        self._saved: TextIO | None = None
        self._buffer = io.StringIO()

    def write(self, text: str) -> int:
        """Write ``text`` to the stream and to the buffer."""
        target = self._stream or self._saved
        if target is not None:
            target.write(text)
        return self._buffer.write(text)

    def flush(self) -> None:
        """Flush the stream."""
        target = self._stream or self._saved
        if target is not None:
            target.flush()

    def getvalue(self) -> str:
        """Everything written so far."""
        return self._buffer.getvalue()

    def fileno(self) -> int:
        """The stream's file descriptor (what is written to it directly is not copied)."""
        target = self._stream or self._saved
        if target is None:
            raise OSError("Tee: no stream")
        return target.fileno()

    def isatty(self) -> bool:
        """Whether the stream is a terminal."""
        target = self._stream or self._saved
        return bool(target is not None and target.isatty())

    @property
    def encoding(self) -> str:  # type: ignore[override]
        """The stream's encoding."""
        target = self._stream or self._saved
        return getattr(target, "encoding", None) or "utf-8"

    def __enter__(self) -> Tee:
        self._saved = sys.stdout
        sys.stdout = self  # type: ignore[assignment]
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        sys.stdout = self._saved  # type: ignore[assignment]
        self._saved = None


def run_recorded(
    name: str,
    parser: argparse.ArgumentParser,
    run: Callable[[argparse.Namespace], object],
    argv: Sequence[str] | None = None,
    *,
    markdown: bool = False,
) -> None:
    """Run a printing benchmark, keeping what it prints with its provenance.

    Adds ``--record`` to ``parser``, parses ``argv``, takes the provenance,
    calls ``run(args)`` with its output copied (:class:`Tee`), and hands the
    output to :func:`finish_record`: always ``target/bench/<name>.txt``,
    with ``--record`` also block ``name`` of ``benchmarks/README.md``.

    Parameters
    ----------
    name : str
        The script's name (``benchmarks/<name>.py``) and block.
    parser : argparse.ArgumentParser
        The script's parser, without ``--record``.
    run : callable
        The benchmark, given the parsed arguments.
    argv : sequence of str, optional
        Arguments (default: ``sys.argv[1:]``).
    markdown : bool, optional
        The script prints Markdown (see :func:`record_block`).
    """
    add_record_argument(parser, name)
    args = parser.parse_args(argv)
    prov = provenance()
    with Tee() as out:
        run(args)
    finish_record(name, out.getvalue(), prov, record=args.record, markdown=markdown)


def add_record_argument(parser: argparse.ArgumentParser, name: str) -> None:
    """Add ``--record`` to a script's argument parser (an :class:`argparse.ArgumentParser`).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The script's parser.
    name : str
        The block of ``benchmarks/README.md`` it rewrites.
    """
    parser.add_argument(
        "--record",
        action="store_true",
        help=f"also put the output, with date, machine and commit, into the {name!r} "
        "block of benchmarks/README.md",
    )


def finish_record(
    name: str, output: str, prov: Mapping[str, Any], *, record: bool, markdown: bool = False
) -> None:
    """Write a printing script's output to ``target/bench/<name>.txt`` and, if asked, its block.

    Parameters
    ----------
    name : str
        The script's block name.
    output : str
        What it printed (from a :class:`Tee`).
    prov : mapping
        Its provenance.
    record : bool
        Also rewrite block ``name`` of ``benchmarks/README.md``.
    markdown : bool, optional
        The output is Markdown (see :func:`record_block`).
    """
    BENCH_DIR.mkdir(parents=True, exist_ok=True)
    lines = header_lines(prov, generator=f"benchmarks/{name}.py")
    text = "\n".join([*lines, "", output.rstrip(), ""])
    (BENCH_DIR / f"{name}.txt").write_text(text, encoding="utf-8")
    if record:
        readme = ROOT / "benchmarks" / "README.md"
        source = f"benchmarks/{name}.py --record"
        record_block(readme, name, output, prov, source=source, markdown=markdown)
        print(f"recorded in {readme.relative_to(ROOT)} (block {name!r})", file=sys.stderr)
