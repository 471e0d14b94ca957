"""The package's folders are its layers: no module imports a layer above its own.

Layers, bottom to top (README "Layout"). A module may import its own layer and the ones
below; ``core/`` (the paper's maths) also imports no simulator, renderer, plotting, YAML or
file-system module, so it can be read and tested as pure numpy.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "geofence_mujoco"

LAYERS: tuple[frozenset[str], ...] = (
    frozenset({"errors", "progress", "provenance", "registration"}),
    frozenset({"core"}),
    frozenset({"robots"}),
    frozenset({"config"}),
    frozenset({"loop"}),
    frozenset({"physics"}),
    frozenset({"video"}),
    frozenset({"runs"}),
    frozenset({"sweep", "envs", "viewer"}),
    frozenset({"api", "cli", "__init__", "__main__"}),
)
"""Each top-level module or folder of the package, by layer (0 = bottom)."""

CORE_FORBIDDEN = frozenset(
    {"mujoco", "dm_control", "cv2", "av", "matplotlib", "yaml", "pyarrow", "gymnasium", "os", "shutil",
     "pathlib", "io", "tempfile", "subprocess", "multiprocessing"}
)  # fmt: skip
"""What ``core/`` may not import: simulators, renderers, plotting, file formats, files and processes."""


def _layer_of(part: str) -> int:
    for index, names in enumerate(LAYERS):
        if part in names:
            return index
    raise AssertionError(f"{part!r} is in no layer of tests/test_layers.py: add it to LAYERS")


def _modules() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def _top(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _imports(path: Path) -> list[str]:
    """Every module name ``path`` imports, relative imports resolved against its package
    (``from a.b import c`` gives ``a.b`` and ``a.b.c``)."""
    names = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            module = _absolute(path, node.module, node.level)
            names.append(module)
            names += [f"{module}.{alias.name}" for alias in node.names]
    return names


def _absolute(path: Path, module: str | None, level: int) -> str:
    """The absolute name of ``from <level dots><module> import ...`` written in ``path``."""
    if level == 0:
        return module or ""
    package = ["geofence_mujoco", *path.relative_to(PACKAGE).parent.parts]
    base = package[: len(package) - (level - 1)]
    return ".".join([*base, module] if module else base)


def test_every_module_has_a_layer():
    for path in _modules():
        _layer_of(_top(path))


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_module_imports_a_layer_above_its_own(path):
    own = _layer_of(_top(path))
    for name in _imports(path):
        parts = name.split(".")
        if parts[0] != "geofence_mujoco" or len(parts) == 1:
            continue
        if (PACKAGE / parts[1]).is_dir() or (PACKAGE / f"{parts[1]}.py").is_file():
            assert _layer_of(parts[1]) <= own, f"{path.relative_to(PACKAGE)} imports {name} (a layer above)"


def test_the_package_root_is_imported_by_no_module_below_the_front_door():
    front = _layer_of("api")
    for path in _modules():
        if _layer_of(_top(path)) < front:
            assert "geofence_mujoco" not in [n for n in _imports(path) if n.count(".") == 0], path


def test_core_is_pure_numpy():
    for path in sorted((PACKAGE / "core").glob("*.py")):
        roots = {name.split(".")[0] for name in _imports(path)}
        assert not roots & CORE_FORBIDDEN, f"{path.name} imports {sorted(roots & CORE_FORBIDDEN)}"
        assert "open(" not in path.read_text(encoding="utf-8"), f"{path.name} opens a file"


def test_the_checker_sees_an_upward_import(tmp_path):
    """The check itself can fail: a core module importing the runner is caught."""
    bad = tmp_path / "bad.py"
    bad.write_text("from geofence_mujoco.runs.runner import run_scenario\nimport mujoco\n", encoding="utf-8")
    names = _imports(bad)
    assert _layer_of(names[0].split(".")[1]) > _layer_of("core")
    assert {n.split(".")[0] for n in names} & CORE_FORBIDDEN == {"mujoco"}
    assert _absolute(PACKAGE / "core" / "control.py", "runs", 2) == "geofence_mujoco.runs"
    assert _absolute(PACKAGE / "core" / "control.py", "geometry", 1) == "geofence_mujoco.core.geometry"
