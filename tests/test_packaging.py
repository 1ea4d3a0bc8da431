"""The distribution's shape: one top-level package, one import direction, one name per module.

The repository keeps its top-level ``controllers/`` and ``mjcf/`` folders; ``pyproject.toml``
maps them into the package as ``odyssey_sim.controllers`` and ``odyssey_sim.mjcf``.
"""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
SETUPTOOLS = PYPROJECT["tool"]["setuptools"]


def _package_folders() -> dict[str, Path]:
    """Every package the source tree holds, by its installed name."""
    out = {}
    mapped = {name: ROOT / folder for name, folder in SETUPTOOLS["package-dir"].items()}
    roots = {"odyssey_sim": ROOT / "odyssey_sim", **mapped}
    for name, folder in roots.items():
        for init in folder.rglob("__init__.py"):
            rel = init.parent.relative_to(folder)
            out[".".join((name, *rel.parts))] = init.parent
    return out


def test_the_distribution_lists_every_package_folder_and_nothing_else():
    assert sorted(SETUPTOOLS["packages"]) == sorted(_package_folders())
    assert all(name.split(".")[0] == "odyssey_sim" for name in SETUPTOOLS["packages"])


def test_controllers_and_models_are_mapped_into_the_package():
    assert SETUPTOOLS["package-dir"] == {
        "odyssey_sim.controllers": "controllers",
        "odyssey_sim.mjcf": "mjcf",
    }
    import odyssey_sim.controllers as ctrl
    import odyssey_sim.mjcf as models

    assert Path(ctrl.__file__).parent == ROOT / "controllers"
    assert Path(models.__file__).parent == ROOT / "mjcf"
    from odyssey_sim.resources import mjcf_path

    assert mjcf_path("oscillator.xml").is_file()


def test_the_repository_tracks_no_symlink():
    # a checkout without symlinks (Windows' default) would build a wheel without what they
    # point to
    listed = subprocess.run(
        ["git", "ls-files", "-s"], cwd=ROOT, capture_output=True, text=True, check=False
    )
    if listed.returncode != 0:
        pytest.skip("not a git checkout")
    links = [line.split()[-1] for line in listed.stdout.splitlines() if line.startswith("120000")]
    assert links == []


def test_the_controllers_folder_refuses_a_second_name():
    # from the repository root the folder is importable as a top-level package: refused
    out = subprocess.run(
        [sys.executable, "-c", "import controllers"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    assert out.returncode != 0
    assert "odyssey_sim.controllers" in out.stderr.splitlines()[-1]


@pytest.mark.slow
def test_no_module_is_imported_under_two_names():
    # import every module of the package (the viewer and env modules may need optional
    # dependencies: skipped where those are missing), then no file may back two modules
    script = (
        "import importlib, pkgutil, sys, odyssey_sim\n"
        "names = [i.name for i in pkgutil.walk_packages(odyssey_sim.__path__, 'odyssey_sim.')\n"
        "         if not i.name.endswith('__main__')]\n"
        "import odyssey_sim.controllers as c\n"
        "names += [i.name for i in pkgutil.walk_packages(c.__path__, 'odyssey_sim.controllers.')]\n"
        "for n in names:\n"
        "    try:\n"
        "        importlib.import_module(n)\n"
        "    except ImportError as e:\n"
        "        print('SKIP', n, e, file=sys.stderr)\n"
        "files = {}\n"
        "for n, m in list(sys.modules.items()):\n"
        "    f = getattr(m, '__file__', None)\n"
        "    if f and n.split('.')[0] in ('odyssey_sim', 'controllers', 'mjcf'):\n"
        "        files.setdefault(f, []).append(n)\n"
        "twice = {f: n for f, n in files.items() if len(n) > 1}\n"
        "tops = sorted({n.split('.')[0] for n in sys.modules} & {'controllers', 'mjcf'})\n"
        "ours = sorted(n for n in sys.modules if n.startswith('odyssey_sim'))\n"
        "print(repr((twice, tops, ours)))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, check=True
    )
    twice, tops, imported = ast.literal_eval(out.stdout.strip().splitlines()[-1])
    assert twice == {}
    assert tops == []
    # the mapped subpackage's modules are among what was imported
    assert {"odyssey_sim.controllers.split_zoh", "odyssey_sim.registry"} <= set(imported)


def _imports(tree: ast.AST) -> list[tuple[str, int]]:
    """Every imported module name with its line, outside ``if TYPE_CHECKING:`` blocks."""
    out: list[tuple[str, int]] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            return
        if isinstance(node, ast.Import):
            out.extend((alias.name, node.lineno) for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.module, node.lineno))
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return out


@pytest.mark.slow
def test_the_package_never_imports_a_controller():
    # one import direction: odyssey_sim.controllers imports odyssey_sim, never the other way
    # (the registry finds controllers by import path, at run time, like a user's)
    offenders = []
    for path in (ROOT / "odyssey_sim").rglob("*.py"):
        for name, line in _imports(ast.parse(path.read_text())):
            top = name.split(".")
            if top[0] == "controllers" or top[:2] == ["odyssey_sim", "controllers"]:
                offenders.append(f"{path.relative_to(ROOT)}:{line} imports {name}")
    assert offenders == []


@pytest.mark.parametrize("name", ["direct-lqr", "nonlinear-thruster", "split-zoh", "dp-allocation"])
def test_registered_controllers_resolve_inside_the_package(name):
    from odyssey_sim.registry import CONTROLLERS, controller_class, controller_config

    cls = controller_class(name)
    assert cls.__module__.startswith("odyssey_sim.controllers.")
    assert controller_config(name) is cls.Config
    assert all(path.startswith("odyssey_sim.controllers.") for path in CONTROLLERS[name])
    assert importlib.import_module(cls.__module__).__file__.startswith(str(ROOT / "controllers"))
