"""The ``mission`` command and its subcommands."""
