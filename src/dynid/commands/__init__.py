"""Subcommands of the ``dynid`` command line, one module each (see :mod:`dynid.cli`)."""
