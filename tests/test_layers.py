"""The import direction of the layers: core <- meshes <- continuum <- micro <- compare <- slab.

Every import of a project package (at module level or inside a function) must point to
the same layer or one below it.  Parsed from the sources, so it fails on the first
upward import anyone adds.
"""

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
LAYERS = ["core", "meshes", "continuum", "micro", "compare", "slab"]
RANK = {name: i for i, name in enumerate(LAYERS)}


def _imports(path: pathlib.Path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.lineno, node.module


def test_every_layer_is_a_package():
    for name in LAYERS:
        assert (ROOT / name / "__init__.py").is_file(), name


@pytest.mark.parametrize("package", LAYERS)
def test_imports_point_down(package):
    upward = []
    for path in sorted((ROOT / package).rglob("*.py")):
        for lineno, module in _imports(path):
            top = module.split(".")[0]
            if top in RANK and RANK[top] > RANK[package]:
                upward.append(f"{path.relative_to(ROOT)}:{lineno} imports {module}")
    assert not upward, "imports that reach up a layer:\n" + "\n".join(upward)


def test_core_imports_nothing_of_the_project():
    for path in sorted((ROOT / "core").rglob("*.py")):
        for lineno, module in _imports(path):
            top = module.split(".")[0]
            assert top not in RANK or top == "core", f"{path.name}:{lineno} imports {module}"


def test_no_function_local_imports_of_project_modules():
    """Project modules are imported at module level, so the import graph the layer test
    reads is the whole graph (no cycle hidden inside a function)."""
    local = []
    for package in LAYERS:
        for path in sorted((ROOT / package).rglob("*.py")):
            tree = ast.parse(path.read_text(), filename=str(path))
            for fn in ast.walk(tree):
                if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    continue
                for node in ast.walk(fn):
                    if isinstance(node, ast.ImportFrom):
                        names = [node.module or ""] if node.level == 0 else ["." * node.level]
                    elif isinstance(node, ast.Import):
                        names = [a.name for a in node.names]
                    else:
                        continue
                    if any(n.startswith(".") or n.split(".")[0] in RANK for n in names):
                        local.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not local, "function-local imports of project modules:\n" + "\n".join(local)
