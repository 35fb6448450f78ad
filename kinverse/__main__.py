"""``python -m kinverse``: the command line."""

from .cli import main

raise SystemExit(main())
