"""The ``simlink`` command, run as ``python -m`` on this package."""

from simlink.cli.main import main

raise SystemExit(main())
