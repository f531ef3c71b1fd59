"""The suite itself: every test module defines tests (a truncated file runs nothing
and fails nothing, so it would pass unseen)."""
import ast
import pathlib

HERE = pathlib.Path(__file__).parent


def test_every_test_module_defines_tests():
    empty = []
    for p in sorted(HERE.glob("test_*.py")):
        tree = ast.parse(p.read_text(encoding="utf-8"))
        if not any(isinstance(n, (ast.FunctionDef, ast.ClassDef)) and n.name.startswith(("test", "Test"))
                   for n in ast.walk(tree)):
            empty.append(p.name)
    assert empty == []
