"""``python -m omnictrl.cli``: the command line."""

from . import main

raise SystemExit(main())
