"""The package boundaries (README, "What is here"), checked on the sources' imports."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROJECT = {"rig", "drivers", "sim", "analysis"}
# what each package may import of the project (besides itself)
ALLOWED = {
    "drivers": {"drivers"},
    # the contract, its one check, and the DAQmx codes the simulated faults raise (a table)
    "sim": {"sim", "drivers.base", "drivers.drive_check", "drivers.daq_errors"},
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


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """Each project module's imports of project modules: at module level and inside functions
    (a lazy import still makes a circle of dependencies), not those under ``if TYPE_CHECKING``
    (never run)."""
    modules = {}
    for pkg in sorted(PROJECT):
        for f in (root / pkg).rglob("*.py"):
            name = ".".join(f.relative_to(root).with_suffix("").parts)
            modules[name.removesuffix(".__init__")] = f

    def resolve(name: str) -> str | None:
        while name and name not in modules:
            name = name.rpartition(".")[0]
        return name or None

    graph = {}
    for name, f in modules.items():
        found: set[str] = set()
        stack = [ast.parse(f.read_text())]
        while stack:
            node = stack.pop()
            for child in ast.iter_child_nodes(node):
                if isinstance(child, ast.If) and ast.unparse(child.test) in (
                        "TYPE_CHECKING", "typing.TYPE_CHECKING"):
                    stack.extend(child.orelse)
                    continue
                if isinstance(child, ast.Import):
                    found.update(a.name for a in child.names)
                elif isinstance(child, ast.ImportFrom) and child.module and child.level == 0:
                    found.add(child.module)
                    found.update(f"{child.module}.{a.name}" for a in child.names)
                stack.append(child)
        graph[name] = {m for m in map(resolve, found) if m is not None and m != name}
    return graph


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each a circle."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_circle_anywhere():
    assert circles(import_graph()) == []


def test_the_circle_check_finds_a_circle(tmp_path):
    """The check above can fail: two modules that import each other, one of them lazily."""
    for pkg in PROJECT:
        (tmp_path / pkg).mkdir()
        (tmp_path / pkg / "__init__.py").write_text("")
    (tmp_path / "rig" / "a.py").write_text("from rig.b import f\n")
    (tmp_path / "rig" / "b.py").write_text("def f():\n    from rig.a import g\n")
    (tmp_path / "rig" / "c.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from rig.a import x\n")
    assert circles(import_graph(tmp_path)) == [["rig.a", "rig.b"]]
