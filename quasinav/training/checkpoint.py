"""Atomic checkpoints with clear errors on corrupt or mismatched files.

A checkpoint is one ``torch.save`` dict with a ``"meta"`` entry (format version, config fingerprint,
iteration). Writing goes to a temporary file in the same directory, is flushed to disk, then renamed
over the target, so a crash mid-write never leaves a truncated checkpoint behind.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

import torch

__all__ = ["CheckpointError", "save_checkpoint", "load_checkpoint", "config_fingerprint", "FORMAT_VERSION"]

FORMAT_VERSION = 1


class CheckpointError(RuntimeError):
    """A checkpoint that cannot be used: corrupt, truncated, another format, or another configuration."""


def config_fingerprint(config: dict) -> str:
    """A stable hash of the parts of a config that must match to resume (JSON-serialisable dict)."""
    return hashlib.sha256(json.dumps(config, sort_keys=True, default=str).encode()).hexdigest()[:16]


def save_checkpoint(path, state: dict, *, fingerprint: str, iteration: int) -> Path:
    """Write ``state`` plus metadata to ``path`` atomically; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = dict(state, meta=dict(format=FORMAT_VERSION, fingerprint=fingerprint, iteration=iteration))
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(payload, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def load_checkpoint(path, *, fingerprint: str | None = None) -> dict:
    """Load a checkpoint written by :func:`save_checkpoint`.

    Raises FileNotFoundError for a missing file and :class:`CheckpointError` for a corrupt file, another
    format version, or (when ``fingerprint`` is given) a checkpoint written under another configuration.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {path} does not exist")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as err:  # torch raises several types for truncated / garbage files
        raise CheckpointError(f"checkpoint {path} is corrupt or truncated ({type(err).__name__}: {err})") from err
    meta = payload.get("meta") if isinstance(payload, dict) else None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT_VERSION:
        raise CheckpointError(f"checkpoint {path} is not a QuasiNav checkpoint of format {FORMAT_VERSION}")
    if fingerprint is not None and meta["fingerprint"] != fingerprint:
        raise CheckpointError(
            f"checkpoint {path} was written under another configuration (fingerprint {meta['fingerprint']}, "
            f"this run {fingerprint}); resume with the run's own config"
        )
    return payload
