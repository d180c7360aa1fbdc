"""Layering rule: no module of jaxses, calibration, benchmarks or tests uses another module's underscore names.

A helper shared by several modules has a public name, in its own module or in a private shared module
(jaxses/_files.py, jaxses/_checks.py, jaxses/hydro/_mesh.py, ...); importing such a private *module*
is allowed, importing a private *name* out of a module is not. Checked statically with `ast`:
`from X import _name` (relative or absolute) and `module._name` on a module bound by an import
(`module._submodule`, a private module, is allowed).
"""

from __future__ import annotations

import ast
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = ("jaxses", "calibration")           # what an absolute import is resolved against
SCANNED = ("jaxses", "calibration", "benchmarks", "tests")

# (file, name) pairs allowed to cross a module border for now (none).
PENDING: set = set()


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def _package_dir(path: pathlib.Path, module: str | None, level: int) -> pathlib.Path | None:
    """The folder (or module file without suffix) an ImportFrom refers to, or None outside the project."""
    if level:
        base = path.parent
        for _ in range(level - 1):
            base = base.parent
    else:
        if module is None or module.split(".")[0] not in PACKAGES:
            return None
        base = ROOT
    for part in module.split(".") if module else ():
        base = base / part
    return base


def _is_module(base: pathlib.Path, name: str) -> bool:
    return (base / f"{name}.py").is_file() or (base / name / "__init__.py").is_file()


def offenders_in(path: pathlib.Path) -> list[str]:
    """The cross-module uses of underscore names in one source file, as 'file:line: what'."""
    rel = path.relative_to(ROOT).as_posix()
    tree = ast.parse(path.read_text(), filename=rel)
    found, modules = [], {}  # name bound to a project module -> its folder (or file without suffix)
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            base = _package_dir(path, node.module, node.level)
            if base is None:  # a third-party or standard-library module
                continue
            for a in node.names:
                if _is_module(base, a.name):
                    modules[a.asname or a.name] = base / a.name
                    continue
                if _private(a.name) and (rel, a.name) not in PENDING:
                    found.append(f"{rel}:{node.lineno}: from {'.' * node.level}{node.module or ''} import {a.name}")
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] in PACKAGES and a.asname:
                    modules[a.asname] = ROOT.joinpath(*a.name.split("."))
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in modules
                and _private(node.attr) and not _is_module(modules[node.value.id], node.attr)
                and (rel, node.attr) not in PENDING):
            found.append(f"{rel}:{node.lineno}: {node.value.id}.{node.attr}")
    return found


def test_no_cross_module_underscore_imports():
    files = [f for pkg in SCANNED for f in sorted((ROOT / pkg).rglob("*.py"))]
    assert len(files) > 20
    offenders = [o for f in files for o in offenders_in(f)]
    assert not offenders, "\n".join(offenders)


def test_the_scan_finds_an_underscore_import(tmp_path, monkeypatch):
    """The checker itself: a private name imported from a sibling module is reported, a private module
    and a public name are not."""
    pkg = tmp_path / "jaxses"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "_helpers.py").write_text("def shared():\n    pass\n")
    (pkg / "a.py").write_text("def _hidden():\n    pass\n")
    (pkg / "b.py").write_text("from . import _helpers\nfrom ._helpers import shared\nfrom .a import _hidden\n"
                              "import jaxses.a as A\nx = A._hidden\nimport jaxses as J\ny = J._helpers\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    assert offenders_in(pkg / "b.py") == ["jaxses/b.py:3: from .a import _hidden", "jaxses/b.py:5: A._hidden"]
    assert offenders_in(pkg / "a.py") == []
