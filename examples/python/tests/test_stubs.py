"""The type stubs cover the native module: every public class, function and method of
`hinged_quad._hinged_quad` is declared in `_hinged_quad.pyi`, and every stub exists."""

from __future__ import annotations

import ast
from pathlib import Path

import hinged_quad
from hinged_quad import _hinged_quad as native

STUB = Path(hinged_quad.__file__).with_name("_hinged_quad.pyi")


def _declared():
    tree = ast.parse(STUB.read_text())
    names, members = set(), {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
        if isinstance(node, ast.ClassDef):
            members[node.name] = {n.name for n in node.body if isinstance(n, ast.FunctionDef)}
    return names, members


def test_every_native_name_and_method_has_a_stub_and_no_stub_is_stale():
    names, members = _declared()
    public = {n for n in dir(native) if not n.startswith("_")}
    assert public - names == set(), "missing from the stubs"
    assert {n for n in names if n not in ("ArrayLike", "Array", "Path")} - public == set(), "stale stubs"
    for cls, declared in members.items():
        actual = {m for m in dir(getattr(native, cls)) if not m.startswith("_")}
        assert actual - declared == set(), (cls, "missing")
        assert {m for m in declared if not m.startswith("_")} - actual == set(), (cls, "stale")
    assert (STUB.parent / "py.typed").exists()
