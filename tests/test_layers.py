"""The package's layers: a module imports its own package or lower layers only, and nothing in
the product imports the evidence (`experiments`). Read from the source with `ast`, so an import
inside a function counts as much as one at the top."""

import ast
from pathlib import Path

from gadp_stack.paths import REPO_ROOT

PACKAGE = REPO_ROOT / "python" / "gadp_stack"

# Lowest first. Foundation modules need nothing of the project but the Rust core; the cell
# interface (the records a cell and the policy exchange) and the typed views of the cell and
# object profiles stand on the core's profiles; the bus, the grasp map and the obstacles' rule
# stand on the foundation; the emulator (a cell) on
# those; datasets on the emulator (collection); the policy on the grasp map, the cell interface and
# the datasets' format; training on the policy; the stack runs the policy in a cell; the driver
# contract checks the stack's robot side; the experiments measure everything; the CLI fronts all of it.
LAYERS = (
    {"core", "paths", "seeds", "terminal", "progress", "torch_runtime"},
    {"cell", "cell_profile", "object_profile"},
    {"bus", "grasp", "obstacles"},
    {"sim"},
    {"data"},
    {"policy"},
    {"training"},
    {"stack"},
    {"driver"},
    {"experiments"},
    {"cli"},
)
RANK = {unit: rank for rank, units in enumerate(LAYERS) for unit in units}
PRODUCT = set().union(*LAYERS) - {"experiments", "cli"}


def unit_of(module: str) -> str:
    """`gadp_stack.policy.runner` -> `policy`; `gadp_stack.paths` -> `paths`."""
    return module.split(".")[1]


def imports_of(path: Path) -> set[str]:
    """Every `gadp_stack.*` module `path` imports, as `gadp_stack.X[.Y]`."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("gadp_stack.")}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "gadp_stack":
                found |= {f"gadp_stack.{a.name}" for a in node.names}
            elif node.module.startswith("gadp_stack."):
                found.add(node.module)
    return found


def modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        if len(parts) > 1:
            out[".".join(parts)] = path
    return out


def test_every_unit_of_the_package_has_a_layer():
    units = {unit_of(m) for m in modules() if m != "gadp_stack.__init__"}
    assert units - set(RANK) == set()


def test_no_module_imports_a_higher_layer_or_a_sibling():
    offending = []
    for module, path in modules().items():
        if module == "gadp_stack.__init__":
            continue
        own = unit_of(module)
        for target in imports_of(path):
            other = unit_of(target)
            if other != own and RANK[other] >= RANK[own]:
                offending.append(f"{module} imports {target}")
    assert offending == []


def test_the_product_never_imports_the_evidence():
    offending = [
        f"{module} imports {target}"
        for module, path in modules().items()
        if module != "gadp_stack.__init__" and unit_of(module) in PRODUCT
        for target in imports_of(path)
        if unit_of(target) == "experiments"
    ]
    assert offending == []


def test_the_policy_talks_to_the_cell_interface_never_to_the_emulator():
    # A real arm's driver implements `gadp_stack.cell.Cell` and plugs into the policy unchanged.
    offending = [
        f"{module} imports {target}"
        for module, path in modules().items()
        if unit_of(module) == "policy"
        for target in imports_of(path)
        if unit_of(target) == "sim"
    ]
    assert offending == []


def test_the_import_reader_sees_imports_inside_functions(tmp_path):
    source = tmp_path / "m.py"
    source.write_text(
        "def f():\n    from gadp_stack.experiments import plots\n    import gadp_stack.sim.env\n"
    )
    # `from P import m` counts as importing P: the layer is what matters, and P is in m's layer.
    assert imports_of(source) == {"gadp_stack.experiments", "gadp_stack.sim.env"}
