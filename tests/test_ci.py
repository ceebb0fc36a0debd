"""CI runs what a user runs: the README's two commands, read from the README itself."""

import importlib.util
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _commands():
    spec = importlib.util.spec_from_file_location("readme_commands", ROOT / ".ci" / "readme_commands.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.commands((ROOT / "README.md").read_text(encoding="utf-8"))


def test_readme_has_exactly_the_two_commands():
    install, tests = _commands()
    assert install.startswith("pip install ") and "slab demo" in install
    assert tests == "python -m pytest -q"


def test_ci_installs_nothing_the_readme_does_not():
    script = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    code = [ln for ln in script.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    installs = [ln for ln in code if "pip install" in ln]
    # the only install of its own is pip upgrading itself; the project comes from the README
    assert installs == ["python -m pip install --quiet --upgrade pip"], installs
    assert any("readme_commands.py README.md" in ln for ln in code)


def test_the_product_cites_no_file_outside_it():
    """The repository documents its own interface: no file refers to the steering folder."""
    hits = []
    for path in ROOT.rglob("*"):
        if ".git" in path.parts or ".ci-venv" in path.parts or not path.is_file():
            continue
        if path.suffix not in (".py", ".md", ".toml", ".txt", ".cfg") or path.name == "test_ci.py":
            continue
        text = path.read_text(encoding="utf-8", errors="ignore")
        if "shared/INTERFACE" in text or "../shared" in text:
            hits.append(str(path.relative_to(ROOT)))
    assert not hits, hits
