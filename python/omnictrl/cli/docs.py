"""``python -m omnictrl.cli.docs``: write or check ``docs/scenarios.md``, generated from the schema.

A maintainer's command, not a subcommand of ``omnictrl``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from ..scenario.docs import DOCS_PATH, render

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """Write, check or print ``docs/scenarios.md``.

    Parameters
    ----------
    argv : sequence of str, optional
        ``[--check | --stdout] [--root DIR]``; default ``sys.argv[1:]``.

    Returns
    -------
    int
        0, or 1 when ``--check`` finds the file out of date.
    """
    parser = argparse.ArgumentParser(prog="python -m omnictrl.cli.docs")
    parser.add_argument("--check", action="store_true", help="exit 1 if the file is out of date")
    parser.add_argument("--stdout", action="store_true", help="print the text instead")
    parser.add_argument(
        "--root", type=Path, default=Path(), help="the repository's root (default: .)"
    )
    args = parser.parse_args(argv)
    text = render()
    path = args.root / DOCS_PATH
    if args.stdout:
        sys.stdout.write(text)
        return 0
    if args.check:
        current = path.read_text(encoding="utf-8") if path.is_file() else ""
        if current != text:
            print(f"{path} is out of date: run python -m omnictrl.cli.docs", file=sys.stderr)
            return 1
        return 0
    path.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
