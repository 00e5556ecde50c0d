"""Package layout: one folder per concept, runtime packages never import ``validation/``, no upward imports.

Every ``import`` / ``from ... import`` of every ``.py`` under ``quasinav/`` is read with :mod:`ast` (at any depth:
inside functions and ``if TYPE_CHECKING`` blocks too), relative imports resolved against the module's package.
"""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import quasinav

ROOT = Path(quasinav.__file__).parent
# lower never imports higher; a package may import itself and anything lower
LAYERS = ("costs", "terrain", "quasimetrics", "transforms", "planning", "envs", "safe", "objectives", "agent", "config",
          "evaluation", "training", "analysis", "validation", "cli")
RUNTIME = ("agent", "envs", "objectives", "safe", "quasimetrics", "planning", "transforms", "terrain", "costs")


def _module_parts(path: Path) -> tuple[str, ...]:
    """``quasinav/planning/oracle.py`` -> ``("quasinav", "planning", "oracle")``; a package is its ``__init__``."""
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return parts[:-1] if parts[-1] == "__init__" else parts


def imported_modules(path: Path) -> list[tuple[int, str]]:
    """``(line, dotted name)`` of everything ``path`` imports, in line order; ``from a import b`` gives ``a.b``
    (``b`` may be a module or a name in ``a``)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    parts = _module_parts(path)
    package = parts if path.name == "__init__.py" else parts[:-1]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                if node.level > len(package):
                    raise ValueError(f"{path}:{node.lineno}: relative import beyond the top-level package")
                base = package[:len(package) - (node.level - 1)]
                module = ".".join([*base, *([node.module] if node.module else [])])
            else:
                module = node.module
            found += [(node.lineno, module if alias.name == "*" else f"{module}.{alias.name}") for alias in node.names]
    return sorted(found)


def layer_of(dotted: str) -> str | None:
    """The concept folder a dotted ``quasinav`` name lies in (None outside ``quasinav`` or at its top level).

    >>> layer_of("quasinav.safe.critics.Critic"), layer_of("torch.nn"), layer_of("quasinav.__version__")
    ('safe', None, None)
    """
    parts = dotted.split(".")
    return parts[1] if parts[0] == "quasinav" and len(parts) > 1 and parts[1] in LAYERS else None


def _sources() -> list[Path]:
    return sorted(ROOT.rglob("*.py"))


def _imports_by_layer():
    """``(file, line, source layer, target layer, imported name)`` of every import between quasinav layers."""
    rows = []
    for path in _sources():
        source = _module_parts(path)
        if len(source) < 2 or source[1] not in LAYERS:  # quasinav/__init__.py, __main__.py
            continue
        for line, name in imported_modules(path):
            target = layer_of(name)
            if target is not None:
                rows.append((path.relative_to(ROOT.parent).as_posix(), line, source[1], target, name))
    return rows


def test_no_module_at_the_top_level_and_every_folder_is_a_layer():
    top = sorted(p.name for p in ROOT.glob("*.py"))
    assert set(top) <= {"__init__.py", "__main__.py"}, f"modules at quasinav/ top level: {top}"
    folders = sorted({p.relative_to(ROOT).parts[0] for p in _sources() if len(p.relative_to(ROOT).parts) > 1})
    assert [f for f in folders if f not in LAYERS] == [], "folders missing from the layer order"


def test_runtime_packages_never_import_validation():
    bad = [f"{file}:{line} imports {name}" for file, line, source, target, name in _imports_by_layer()
           if source in RUNTIME and target == "validation"]
    assert bad == []


def _upward_imports() -> list[tuple[str, str, str]]:
    """``(file, imported name, "target above source")`` of every import of a higher layer."""
    rank = {name: k for k, name in enumerate(LAYERS)}
    return [(file, name, f"{target} above {source}") for file, _, source, target, name in _imports_by_layer()
            if rank[target] > rank[source]]


def test_no_upward_import():
    assert _upward_imports() == []


@pytest.mark.skipif(shutil.which("git") is None or not (ROOT.parent / ".git").exists(), reason="not a git checkout")
def test_no_tracked_file_matches_an_ignore_pattern():
    tracked_ignored = subprocess.run(["git", "ls-files", "-ci", "--exclude-standard"], cwd=ROOT.parent, check=True,
                                     capture_output=True, text=True).stdout.split()
    assert tracked_ignored == []


def test_the_import_reader_resolves_relative_and_nested_imports(tmp_path, monkeypatch):
    """A hand-written package: absolute, relative (one and two levels), inside a function, from a package."""
    package = tmp_path / "quasinav" / "envs"
    package.mkdir(parents=True)
    (package / "__init__.py").write_text("from .twin import Twin\n")
    (package / "twin.py").write_text(
        "import quasinav.costs.energy as e\nfrom . import base\nfrom ..validation import gridworld\n"
        "def f():\n    from quasinav.cli.demo import main\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path / "quasinav")
    assert imported_modules(package / "twin.py") == [
        (1, "quasinav.costs.energy"), (2, "quasinav.envs.base"), (3, "quasinav.validation.gridworld"),
        (5, "quasinav.cli.demo.main")]
    assert imported_modules(package / "__init__.py") == [(1, "quasinav.envs.twin.Twin")]
