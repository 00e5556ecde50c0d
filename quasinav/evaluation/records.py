"""Strict JSON for every record the project writes (``eval.json``, summaries, episode files).

Python's ``json`` writes ``NaN`` and ``Infinity``, which strict parsers (JavaScript, ``jq``, most databases)
reject. Undefined metrics (a ratio over zero reached episodes) become ``null`` here, and reading gives them
back as ``NaN`` so that averaging code keeps working.

Example:
    >>> import math
    >>> text = dumps({"ratio": float("nan"), "rows": [1.0, float("inf")], "n": 3})
    >>> text
    '{"ratio": null, "rows": [1.0, null], "n": 3}'
    >>> math.isnan(loads(text)["ratio"])
    True
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

__all__ = ["dumps", "loads", "write_json", "read_json"]


def _finite(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def _nan_for_null(value):
    if value is None:
        return math.nan
    if isinstance(value, dict):
        return {k: _nan_for_null(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_nan_for_null(v) for v in value]
    return value


def dumps(record, indent: int | None = None) -> str:
    """``record`` as strict JSON: non-finite floats become ``null``; never writes ``NaN``."""
    return json.dumps(_finite(record), indent=indent, allow_nan=False)


def loads(text: str, null_as_nan: bool = True):
    """Parse strict JSON (``NaN`` literals are rejected); ``null`` numbers come back as ``NaN`` by default."""
    def reject(constant):
        raise ValueError(f"non-standard JSON constant {constant!r}")

    value = json.loads(text, parse_constant=reject)
    return _nan_for_null(value) if null_as_nan else value


def write_json(path, record, indent: int = 2) -> Path:
    """Write ``record`` to ``path`` atomically (temporary file + rename), creating its folder."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(dumps(record, indent=indent))
    os.replace(tmp, path)
    return path


def read_json(path, null_as_nan: bool = True):
    """Read a file written by :func:`write_json` (see :func:`loads`)."""
    return loads(Path(path).read_text(), null_as_nan=null_as_nan)
