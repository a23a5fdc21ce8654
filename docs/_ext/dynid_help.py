"""A Sphinx directive that prints a ``dynid`` command's ``--help``, taken from the parser itself.

```{dynid-help} identify
```

renders ``dynid identify --help`` as a literal block, so every command page shows the flags the
code defines (a renamed or added flag shows up at the next build).
"""

from __future__ import annotations

import argparse

from docutils import nodes
from sphinx.util.docutils import SphinxDirective


def command_help(name: str) -> str:
    """The text ``dynid NAME --help`` prints."""
    from dynid.cli import COMMANDS, build_parser

    if name not in COMMANDS:
        raise ValueError(f"unknown dynid command {name!r} (known: {', '.join(COMMANDS)})")
    parser = build_parser(name)
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action.choices[name].format_help()
    raise ValueError(f"dynid {name}: no subparser")  # pragma: no cover


class DynidHelp(SphinxDirective):
    """``{dynid-help} COMMAND``: the command's ``--help`` as a literal block."""

    required_arguments = 1
    has_content = False

    def run(self) -> list[nodes.Node]:
        """The literal block, or a warning naming the command and the error."""
        name = self.arguments[0]
        try:
            text = command_help(name)
        except Exception as err:  # a broken command must fail the -W build, with the reason
            return [self.state.document.reporter.warning(f"dynid-help {name}: {err}")]
        block = nodes.literal_block(text, text)
        block["language"] = "text"
        return [block]


def setup(app):  # noqa: D103
    app.add_directive("dynid-help", DynidHelp)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
