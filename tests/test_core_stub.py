"""`core.pyi` is kept by hand: it must name exactly what the built `gadp_stack.core` exports, class
by class, with the same parameters, so that the stub cannot drift from the bindings."""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import pytest

import gadp_stack.core as core

STUB = ast.parse(Path(core.__file__).with_name("core.pyi").read_text())


def _public(name: str) -> bool:
    return not name.startswith("_")


def _names(body: list[ast.stmt]) -> dict[str, ast.stmt]:
    """The classes, functions and variables a stub body defines (imports are not exports)."""
    found: dict[str, ast.stmt] = {}
    for node in body:
        if isinstance(node, ast.ClassDef | ast.FunctionDef):
            found[node.name] = node
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            found[node.target.id] = node
        elif isinstance(node, ast.Assign):
            found.update((t.id, node) for t in node.targets if isinstance(t, ast.Name))
    return {name: node for name, node in found.items() if _public(name)}


STUB_NAMES = _names(STUB.body)
STUB_CLASSES = {name: node for name, node in STUB_NAMES.items() if isinstance(node, ast.ClassDef)}


def _is_exception(name: str) -> bool:
    return issubclass(getattr(core, name), BaseException)


def _runtime_members(cls: type) -> set[str]:
    """Public members of a class less what it inherits from a builtin base (`object`, `ValueError`)."""
    inherited = set().union(*(dir(base) for base in cls.__mro__ if base.__module__ == "builtins"))
    return {name for name in dir(cls) if _public(name) and name not in inherited}


def test_module_names_match_the_stub():
    assert set(STUB_NAMES) == {name for name in dir(core) if _public(name)}


@pytest.mark.parametrize("name", sorted(STUB_CLASSES))
def test_class_members_match_the_stub(name):
    members = _names(STUB_CLASSES[name].body)
    if _is_exception(name):
        # An exception's annotations are instance attributes, set when it is raised (checked below).
        members = {n: node for n, node in members.items() if not isinstance(node, ast.AnnAssign)}
    assert set(members) == _runtime_members(getattr(core, name))


def test_profile_error_attributes_match_the_stub():
    with pytest.raises(core.ProfileError) as refused:
        core.GripperProfile.from_yaml("name: [", source="broken.yaml")
    assert {n for n in vars(refused.value) if _public(n)} == set(_names(STUB_CLASSES["ProfileError"].body))


def _stub_callables() -> dict[str, tuple[ast.FunctionDef, str, str | None]]:
    """`qualified name: (stub definition, name in the module, member)` of every function, method
    and constructor the stub declares; properties are attributes, not callables."""
    found = {
        name: (node, name, None) for name, node in STUB_NAMES.items() if isinstance(node, ast.FunctionDef)
    }
    for cls_name, cls in STUB_CLASSES.items():
        for node in cls.body:
            if not isinstance(node, ast.FunctionDef):
                continue
            if not any(isinstance(d, ast.Name) and d.id == "property" for d in node.decorator_list):
                member = None if node.name == "__init__" else node.name
                found[f"{cls_name}.{node.name}"] = (node, cls_name, member)
    return found


STUB_CALLABLES = _stub_callables()


@pytest.mark.parametrize("qualname", sorted(STUB_CALLABLES))
def test_parameters_match_the_stub(qualname):
    stub, name, member = STUB_CALLABLES[qualname]
    runtime = getattr(core, name) if member is None else getattr(getattr(core, name), member, None)
    assert runtime is not None, f"{qualname} is not in the built module"
    args = stub.args.args
    if args and args[0].arg == "self":
        args = args[1:]
    first_default = len(args) - len(stub.args.defaults)
    declared = [(a.arg, i >= first_default) for i, a in enumerate(args)]
    parameters = [p for p in inspect.signature(runtime).parameters.values() if p.name != "self"]
    assert declared == [(p.name, p.default is not p.empty) for p in parameters], qualname
    # The bindings render a default that is not a literal (a Rust constant, `Vec::new()`) as `...`.
    stub_defaults = dict(zip([a.arg for a in args[first_default:]], stub.args.defaults, strict=True))
    for p in parameters:
        if p.name in stub_defaults and p.default is not Ellipsis:
            assert ast.literal_eval(stub_defaults[p.name]) == p.default, f"{qualname}({p.name})"
