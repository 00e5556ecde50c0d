"""Writing the markdown reports that the scripts put in ``results/``."""

from __future__ import annotations

import os
import platform
import shlex
import sys
from pathlib import Path

import torch

__all__ = ["write_report", "machine_description", "script_command", "report_header"]


def machine_description() -> str:
    """One line naming the machine the numbers of a report came from."""
    return (f"{platform.node()}, {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
            f"Python {platform.python_version()}, torch {torch.__version__}, {torch.get_num_threads()} torch thread(s)")


def script_command(script, argv=None) -> str:
    """The command line that made a report: ``python scripts/<script's file name> <argv>`` (``argv``: the
    arguments the script's ``main`` got; ``None``: this process's).

    >>> script_command("/repo/scripts/asymmetry.py", ["--in", "results/runs/table1/hill"])
    'python scripts/asymmetry.py --in results/runs/table1/hill'
    """
    return shlex.join(["python", f"scripts/{Path(script).name}", *(sys.argv[1:] if argv is None else argv)])


def report_header(command: str) -> list[str]:
    """A report's first lines after its title: the command that made it and this machine."""
    return [f"Command: `{command}`  ", f"Machine: {machine_description()}  "]


def write_report(path, lines) -> str:
    """Write ``lines`` (a list of lines or one text) to ``path``, creating its folder, and print it.

    >>> import tempfile, os
    >>> out = os.path.join(tempfile.mkdtemp(), "sub", "r.md")
    >>> write_report(out, ["# title", "row"]) == open(out).read()
    # title
    row
    <BLANKLINE>
    True
    """
    text = lines if isinstance(lines, str) else "\n".join(lines)
    text = text if text.endswith("\n") else text + "\n"
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    print(text)
    return text
