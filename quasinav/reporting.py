"""Writing the markdown reports that the scripts put in ``results/``."""

from __future__ import annotations

from pathlib import Path

__all__ = ["write_report"]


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
