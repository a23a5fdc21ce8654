"""The version of dynid (as in ``pyproject.toml``).

A module of its own, so that the command line reads it without importing the library.
"""

__version__ = "0.1.0"
