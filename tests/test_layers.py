"""The package layers: lc_envs (plants, tasks, models) <- baselines (controllers, policies,
residual wrappers) <- eval (harness) <- train (lc-train). No module imports from a layer
above its own, at module level or inside a function."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("lc_envs", "baselines", "eval", "train")


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, top-level package) of every import statement in a file, wherever it stands."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name.split(".")[0]) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.lineno, node.module.split(".")[0]))
    return out


def _upward(package: str, root: Path = ROOT) -> list[str]:
    rank = LAYERS.index(package)
    found = []
    for path in sorted((root / package).rglob("*.py")):
        for line, imported in _imports(path):
            if imported in LAYERS and LAYERS.index(imported) > rank:
                found.append(f"{path.relative_to(root)}:{line} imports {imported}")
    return found


@pytest.mark.parametrize("package", LAYERS)
def test_no_import_from_a_higher_layer(package):
    assert _upward(package) == []


def test_the_check_finds_an_upward_import(tmp_path):
    """The walk sees imports inside functions too (a deliberately wrong module must fail)."""
    fake = tmp_path / "lc_envs"
    fake.mkdir()
    (fake / "bad.py").write_text("def f():\n    from baselines import make_controller\n    return make_controller\n")
    assert _upward("lc_envs", tmp_path) == ["lc_envs/bad.py:2 imports baselines"]
