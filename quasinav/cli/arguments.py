"""The argparse set-up shared by the argparse entry points: the module docstring as help, defaults shown.

Example:
    >>> parser = parser_for("quasinav-x", "Do x.\\n\\n    quasinav-x --n 3   # three times")
    >>> _ = parser.add_argument("--n", type=int, default=1, help="how many times")
    >>> print(parser.format_help())  # doctest: +NORMALIZE_WHITESPACE
    usage: quasinav-x [-h] [--n N]
    <BLANKLINE>
    Do x.
    <BLANKLINE>
        quasinav-x --n 3   # three times
    <BLANKLINE>
    options:
      -h, --help  show this help message and exit
      --n N       how many times (default: 1)
    <BLANKLINE>
"""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["parser_for", "add_run_inputs"]


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Each option's default after its help (none for a required option or an empty default); the
    description's own line breaks kept."""

    def _get_help_string(self, action):
        if action.default is None or action.default == []:
            return action.help
        return super()._get_help_string(action)


def parser_for(prog: str, doc: str) -> argparse.ArgumentParser:
    """An ``ArgumentParser`` named ``prog`` whose description is ``doc`` (a module docstring), whole."""
    return argparse.ArgumentParser(prog=prog, description=doc.strip(), formatter_class=_HelpFormatter)


def add_run_inputs(parser: argparse.ArgumentParser) -> None:
    """The options naming which training runs a results tool reads: ``--in`` (one or more folders, searched
    below) and ``--select KEY=VALUE`` (repeatable; parse with :func:`quasinav.analysis.aggregate.parse_selection`)."""
    parser.add_argument("--in", dest="inputs", type=Path, nargs="+", required=True,
                        help="one or more folders of runs (searched below)")
    parser.add_argument("--select", action="append", metavar="KEY=VALUE",
                        help="keep only runs whose config has this value, e.g. algo.name=quasinav (repeatable)")
