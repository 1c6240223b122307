"""The packages' seams, read from the source: who may import whom, and only what a package exports.

Rules (docs/ARCHITECTURE.md):

* each package imports only the packages its row of :data:`MAY_IMPORT` names (storage knows nothing
  of learning; the simulator and the driver nothing of the learning they serve);
* across packages, a module is imported only if its package lists it in ``__all__`` (its public
  modules), and a name only if that module lists it in its own ``__all__``.

Static (the import statements, parsed with :mod:`ast`), so a lazy import inside a function counts too.
"""

from __future__ import annotations

import ast
import pathlib
from collections.abc import Iterator

import pytest

SRC = pathlib.Path(__file__).resolve().parents[1] / "src"
OURS = sorted(p.name for p in SRC.iterdir() if (p / p.name / "__init__.py").is_file())

MAY_IMPORT: dict[str, set[str]] = {
    "saccade_core": set(),
    "saccade_ros": {"saccade_core", "saccade_interfaces"},
    "saccade_model": {"saccade_core"},
    "saccade_sim": {"saccade_core", "saccade_ros", "saccade_interfaces"},
    "saccade_ptu_driver": {"saccade_core", "saccade_ros", "saccade_interfaces"},
    "saccade_stereo_camera": {"saccade_core", "saccade_ros", "saccade_interfaces"},
    "saccade_bag": {"saccade_core", "saccade_ros", "saccade_interfaces"},
    "saccade_learner": {"saccade_core", "saccade_model", "saccade_bag", "saccade_ros", "saccade_interfaces"},
    "saccade_controller": {"saccade_core", "saccade_model", "saccade_ros", "saccade_interfaces"},
    "saccade_description": {"saccade_core", "saccade_sim", "saccade_model", "saccade_ros", "saccade_interfaces"},
    "saccade_bringup": set(OURS) | {"saccade_interfaces"},
}


def _literal_all(tree: ast.Module) -> list[str] | None:
    for node in tree.body:
        targets = node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(node, ast.AnnAssign) else []
        if any(isinstance(t, ast.Name) and t.id == "__all__" for t in targets) and node.value is not None:
            return [str(v) for v in ast.literal_eval(node.value)]
    return None


def _exports(module: str) -> list[str] | None:
    """The ``__all__`` of ``pkg`` or ``pkg.mod`` (None: the module has none or does not exist)."""
    parts = module.split(".")
    path = SRC / parts[0] / parts[0] / ("__init__.py" if len(parts) == 1 else "/".join(parts[1:]) + ".py")
    if not path.is_file():
        return None
    return _literal_all(ast.parse(path.read_text(encoding="utf-8")))


def _imports(package: str) -> Iterator[tuple[str, int, str, list[str]]]:
    """``(file, line, imported module, names)`` for every absolute import of one of our packages in ``package``."""
    for path in sorted((SRC / package / package).rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.split(".")[0].startswith("saccade_"):
                        yield str(path.relative_to(SRC)), node.lineno, alias.name, []
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module and node.module.startswith("saccade_"):
                yield str(path.relative_to(SRC)), node.lineno, node.module, [a.name for a in node.names]


def test_every_package_has_a_row() -> None:
    assert set(OURS) - {"saccade_interfaces"} <= set(MAY_IMPORT), f"packages without a rule: {set(OURS) - set(MAY_IMPORT)}"


@pytest.mark.parametrize("package", [p for p in OURS if p != "saccade_interfaces"])
def test_a_package_imports_only_what_it_may(package: str) -> None:
    bad = [f"{f}:{line}: {mod}" for f, line, mod, _ in _imports(package) if mod.split(".")[0] != package and mod.split(".")[0] not in MAY_IMPORT[package]]
    assert bad == [], f"{package} may import only {sorted(MAY_IMPORT[package])}:\n" + "\n".join(bad)


@pytest.mark.parametrize("package", [p for p in OURS if p != "saccade_interfaces"])
def test_across_packages_only_exported_names_are_imported(package: str) -> None:
    bad = []
    for f, line, mod, names in _imports(package):
        top = mod.split(".")[0]
        if top in (package, "saccade_interfaces"):
            continue
        public_modules = _exports(top) or []
        if "." in mod:
            if mod.split(".")[1] not in public_modules:
                bad.append(f"{f}:{line}: module {mod} is not in {top}.__all__")
                continue
            exported = _exports(mod) or []
            bad += [f"{f}:{line}: {mod}.{n} is not in {mod}.__all__" for n in names if n not in exported]
        else:
            bad += [f"{f}:{line}: {top}.{n} is not in {top}.__all__" for n in names if n not in public_modules]
    assert bad == [], "imports of names other packages do not export:\n" + "\n".join(bad)
