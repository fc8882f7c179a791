"""The type stubs cover the native module: every public class, function and method of
`hinged_quad._hinged_quad` is declared in `_hinged_quad.pyi`, and every stub exists."""

from __future__ import annotations

import ast
import inspect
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


def _stub_parameters(fn: ast.FunctionDef):
    """(name, keyword_only) of a stub's parameters, without `self`."""
    a = fn.args
    positional = [(p.arg, False) for p in a.posonlyargs + a.args]
    return [p for p in positional if p[0] != "self"] + [(p.arg, True) for p in a.kwonlyargs]


def _native_parameters(obj):
    sig = inspect.signature(obj)
    return [
        (p.name, p.kind is inspect.Parameter.KEYWORD_ONLY)
        for p in sig.parameters.values()
        if p.name != "self"
    ]


def test_every_stub_signature_names_the_native_parameters():
    # A keyword argument added to the bindings (relax_unreachable_margins, say) and not to
    # the stubs is caught here: the stubs would reject a call the module accepts.
    tree = ast.parse(STUB.read_text())
    checked = 0
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            assert _stub_parameters(node) == _native_parameters(getattr(native, node.name)), node.name
            checked += 1
        if not isinstance(node, ast.ClassDef):
            continue
        cls = getattr(native, node.name)
        for fn in node.body:
            if not isinstance(fn, ast.FunctionDef):
                continue
            if fn.name.startswith("__") and fn.name != "__init__":
                continue  # slot wrappers: the protocol's own parameter names
            if any(isinstance(d, ast.Name) and d.id == "property" for d in fn.decorator_list):
                continue
            target = cls if fn.name == "__init__" else getattr(cls, fn.name, None)
            if target is None or (fn.name == "__init__" and cls.__text_signature__ is None):
                continue
            try:
                native_params = _native_parameters(target)
            except (ValueError, TypeError):
                continue  # no text signature (a slot wrapper such as __getitem__)
            assert _stub_parameters(fn) == native_params, (node.name, fn.name)
            checked += 1
    assert checked > 60, checked
