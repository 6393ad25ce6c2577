"""The product's code stays in reviewable pieces: no module over 500 lines, no function over 80
lines or with more than 8 parameters (`self` aside). The evidence (`experiments/`) is held to it
for `evaluate()`, the one entry every evaluation goes through. Read from the source with `ast`."""

import ast
from pathlib import Path

from gadp_stack.paths import REPO_ROOT

PACKAGE = REPO_ROOT / "python" / "gadp_stack"
MAX_MODULE_LINES = 500
MAX_FUNCTION_LINES = 80
MAX_PARAMETERS = 8


def product_modules() -> list[Path]:
    return sorted(p for p in PACKAGE.rglob("*.py") if "experiments" not in p.relative_to(PACKAGE).parts)


def functions(path: Path) -> list[ast.FunctionDef | ast.AsyncFunctionDef]:
    tree = ast.parse(path.read_text(), str(path))
    return [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))]


def parameters(f: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    a = f.args
    names = [*a.posonlyargs, *a.args, *a.kwonlyargs, *filter(None, (a.vararg, a.kwarg))]
    return len([n for n in names if n.arg not in ("self", "cls")])


def oversized(paths: list[Path]) -> list[tuple[str, str, int, int]]:
    """`(file, function, lines, parameters)` of every function over a limit."""
    found = []
    for path in paths:
        for f in functions(path):
            lines = f.end_lineno - f.lineno + 1
            if lines > MAX_FUNCTION_LINES or parameters(f) > MAX_PARAMETERS:
                found.append((path.name, f.name, lines, parameters(f)))
    return found


def test_no_product_module_is_over_500_lines():
    lines = {p.relative_to(PACKAGE).as_posix(): len(p.read_text().splitlines()) for p in product_modules()}
    assert {m: n for m, n in lines.items() if n > MAX_MODULE_LINES} == {}


def test_no_product_function_is_over_80_lines_or_takes_more_than_8_parameters():
    assert oversized(product_modules()) == []


def test_evaluate_is_held_to_the_same_sizes():
    evaluate = [f for f in functions(PACKAGE / "experiments" / "evaluate.py") if f.name == "evaluate"]
    assert len(evaluate) == 1
    assert evaluate[0].end_lineno - evaluate[0].lineno + 1 <= MAX_FUNCTION_LINES
    assert parameters(evaluate[0]) <= MAX_PARAMETERS


def test_the_reader_counts_lines_and_parameters_self_aside(tmp_path):
    source = tmp_path / "m.py"
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    many = ", ".join(f"p{i}" for i in range(MAX_PARAMETERS + 1))
    source.write_text(
        f"class C:\n    def m(self, a, *b, c, **d):\n        pass\n\n"
        f"def long():\n{body}\n\ndef wide({many}):\n    pass\n"
    )
    assert parameters(next(f for f in functions(source) if f.name == "m")) == 4
    assert oversized([source]) == [
        ("m.py", "long", MAX_FUNCTION_LINES + 1, 0),
        ("m.py", "wide", 2, MAX_PARAMETERS + 1),
    ]
