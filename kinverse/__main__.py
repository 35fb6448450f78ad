"""``python -m kinverse``: the command line."""

from kinverse.cli import main

raise SystemExit(main())
