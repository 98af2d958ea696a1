"""``python -m flexdyn.cli ...`` is the ``flexdyn`` command."""

from flexdyn.cli import main

raise SystemExit(main())
