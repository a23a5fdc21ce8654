"""``python -m dynid`` runs the command line."""

from dynid.cli import entry

entry()
