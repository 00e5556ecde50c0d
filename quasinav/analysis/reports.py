"""Writing the markdown reports that the scripts put in ``results/``."""

from __future__ import annotations

import os
import platform
from pathlib import Path

import torch

__all__ = ["write_report", "machine_description"]


def machine_description() -> str:
    """One line naming the machine the numbers of a report came from."""
    return (f"{platform.node()}, {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
            f"Python {platform.python_version()}, torch {torch.__version__}, {torch.get_num_threads()} torch thread(s)")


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
