"""One strict-JSON file per finished evaluation episode, ``<out_dir>/episodes/<k>.json``, keyed so that a rerun
reuses an episode only when it would compute the very same one.

The key hashes the caller's ``policy_id`` (what identifies the policy: e.g. a checkpoint's frames and a hash of
its state), the settings that shape an episode and the episode itself (index, map seed, start, goal). A file
under another key is never read back (it gets rerun and overwritten). The key cannot see the code: after
changing the simulator or the metrics, delete ``episodes/``.

Example:
    >>> import tempfile
    >>> out = Path(tempfile.mkdtemp())
    >>> key = episode_key("policy-a", {"max_steps": 20}, {"index": 0, "map_seed": 1000})
    >>> path = write_episode(out, 0, key, {"policy_id": "policy-a", "row": {"energy_J": 12.5}})
    >>> path.relative_to(out).as_posix(), read_episode(out, 0, key)["row"]
    ('episodes/0.json', {'energy_J': 12.5})
    >>> read_episode(out, 0, episode_key("policy-b", {"max_steps": 20}, {"index": 0, "map_seed": 1000})) is None
    True
"""

from __future__ import annotations

import hashlib
import json
import logging
from pathlib import Path

from omegaconf import OmegaConf

from quasinav.evaluation.records import read_json, write_json

__all__ = ["episode_key", "episode_settings", "episode_path", "write_episode", "read_episode", "EXECUTION_ONLY"]

log = logging.getLogger(__name__)

# config keys that decide how an evaluation runs, not what an episode computes (threads neither: every episode
# runs on one torch thread); the episode files' keys ignore them
EXECUTION_ONLY = ("logger", "threads", "eval.workers", "eval.episode_timeout_s", "eval.episodes", "eval.every")


def episode_key(policy_id: str, settings: dict, episode: dict) -> str:
    """A hash of everything that decides one episode's result (``settings`` and ``episode``: JSON-serialisable)."""
    text = json.dumps(dict(policy_id=str(policy_id), settings=settings, episode=episode), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def episode_settings(cfg, backend: str) -> dict:
    """The config as it shapes an episode's result: all of it but how the evaluation is executed
    (:data:`EXECUTION_ONLY`: processes, time limit, episode count, logging), plus the ``backend`` used."""
    settings = OmegaConf.to_container(cfg, resolve=True, enum_to_str=True)
    for dotted in EXECUTION_ONLY:
        *parents, leaf = dotted.split(".")
        node = settings
        for parent in parents:
            node = node[parent]
        node.pop(leaf, None)
    return dict(settings, eval_backend=backend)


def episode_path(out_dir, index: int) -> Path:
    """Where episode ``index`` of an evaluation into ``out_dir`` is recorded."""
    return Path(out_dir) / "episodes" / f"{index}.json"


def write_episode(out_dir, index: int, key: str, record: dict) -> Path:
    """Write one finished episode's ``record`` under ``key``, atomically; returns the path."""
    return write_json(episode_path(out_dir, index), dict(record, key=key))


def read_episode(out_dir, index: int, key: str) -> dict | None:
    """The recorded episode ``index`` if it was written under ``key``, else ``None`` (missing, other key, or
    unreadable: a file that is not strict JSON is rerun, with a warning)."""
    path = episode_path(out_dir, index)
    if not path.is_file():
        return None
    try:
        record = read_json(path)
    except ValueError as err:
        log.warning("ignoring unreadable episode file %s (%s)", path, err)
        return None
    return record if isinstance(record, dict) and record.get("key") == key else None
