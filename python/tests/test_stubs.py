"""The type stubs the wheel ships (scorbot_sim/_core.pyi) name what the extension has: every
public class, function and member, no more and no fewer."""

from __future__ import annotations

import ast
from pathlib import Path

import scorbot_sim
from scorbot_sim import _core

PACKAGE = Path(scorbot_sim.__file__).parent


def stub_tree() -> ast.Module:
    return ast.parse((PACKAGE / "_core.pyi").read_text())


def public(names) -> set[str]:
    return {n for n in names if not n.startswith("_")}


def test_the_wheel_ships_the_stubs_and_the_typed_marker():
    assert (PACKAGE / "_core.pyi").is_file()
    assert (PACKAGE / "py.typed").is_file()


def test_the_stubs_name_every_public_class_function_and_constant_of_the_extension():
    tree = stub_tree()
    stubbed = {n.name for n in tree.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    stubbed |= {
        n.target.id for n in tree.body if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)
    }
    # `Controller` is a protocol for type checkers only: what `run` accepts.
    assert public(stubbed) - {"Controller"} == public(dir(_core))


def test_the_stubs_name_every_public_member_of_each_class():
    for node in stub_tree().body:
        if not isinstance(node, ast.ClassDef) or node.name == "Controller":
            continue
        members = set()
        for item in node.body:
            if isinstance(item, ast.FunctionDef):
                members.add(item.name)
            elif isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
                members.add(item.target.id)
        runtime = getattr(_core, node.name)
        if issubclass(runtime, BaseException):
            # Exceptions inherit their members; the stub adds only `result`.
            assert public(members) <= {"result"}, node.name
            continue
        assert public(members) == public(dir(runtime)), node.name
