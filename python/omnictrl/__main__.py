"""``python -m omnictrl``: the command line."""

from .cli import main

raise SystemExit(main())
