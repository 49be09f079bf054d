"""The package boundaries (README, "What is here"), checked on the sources' imports."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROJECT = {"rig", "drivers", "sim", "analysis"}
# what each package may import of the project (besides itself)
ALLOWED = {
    "drivers": {"drivers"},
    "sim": {"sim", "drivers.base", "drivers.drive_check"},  # the contract and its one check
    "analysis": {"analysis", "sim.motor"},
    "rig": PROJECT,
}
HARDWARE = {"nidaqmx", "pyvisa"}


def imports(path: Path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, node
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module, node


def test_each_package_imports_only_what_it_may():
    bad = []
    for pkg, allowed in ALLOWED.items():
        for f in (ROOT / pkg).rglob("*.py"):
            for name, node in imports(f):
                top = name.split(".")[0]
                if top not in PROJECT:
                    continue
                if not any(name == a or name.startswith(a + ".") or a == top and "." not in a
                           for a in allowed):
                    bad.append(f"{f.relative_to(ROOT)}:{node.lineno} imports {name}")
    assert not bad, bad


def test_hardware_libraries_only_in_drivers_and_only_lazily():
    for pkg in ("rig", "sim", "analysis"):
        for f in (ROOT / pkg).rglob("*.py"):
            for name, node in imports(f):
                assert name.split(".")[0] not in HARDWARE, f"{f}:{node.lineno} imports {name}"
    for f in (ROOT / "drivers").rglob("*.py"):
        tree = ast.parse(f.read_text())
        for node in tree.body:  # module level: no hardware import at import time
            if isinstance(node, ast.Import | ast.ImportFrom):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else [
                    node.module or ""]
                assert not any(n.split(".")[0] in HARDWARE for n in names), f"{f}:{node.lineno}"


def test_nothing_imports_rig_outside_rig_and_tests():
    for pkg in ("drivers", "sim", "analysis"):
        for f in (ROOT / pkg).rglob("*.py"):
            for name, node in imports(f):
                assert name.split(".")[0] != "rig", f"{f}:{node.lineno} imports {name}"
