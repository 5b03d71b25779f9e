"""The ``simlink`` command and its subcommands."""
