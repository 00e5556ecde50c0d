"""Where the Hydra configs live: the repo's ``conf/`` in a checkout or editable install, else the packaged copy."""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parents[1]  # quasinav/


def config_dir() -> str:
    """Absolute path of the Hydra config directory."""
    repo_conf = _PACKAGE.parent / "conf"
    return str(repo_conf if (repo_conf / "train.yaml").exists() else _PACKAGE / "conf")
