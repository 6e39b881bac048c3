"""The house rules, checked on the source: no import cycle (imports inside functions
included), no module over 600 lines, no function over 80 lines outside numba kernels, a
test file for every module with logic, and the numeric cores free of the edges' packages."""

import ast
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "cfplan"
EDGES = ("pybullet", "torch", "h5py", "hebo", "typer", "ompl", "dask", "matplotlib")
PURE = ("core", "perception", "robot", "planner")  # numeric cores: shapes in, shapes out


def modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def imports(name: str, path: Path, known: dict) -> set[str]:
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([node.module] if node.module else []))
            found |= {c for c in [base, *(f"{base}.{a.name}" for a in node.names)] if c in known}
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name in known}
    return found - {name}


def test_no_import_cycle():
    known = modules()
    graph = {name: imports(name, path, known) for name, path in known.items()}
    state: dict[str, int] = defaultdict(int)  # 0 new, 1 on the stack, 2 done

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            assert state[nxt] != 1, "import cycle: " + " -> ".join([*stack, node, nxt])
            if state[nxt] == 0:
                visit(nxt, [*stack, node])
        state[node] = 2

    for name in sorted(graph):
        if state[name] == 0:
            visit(name, [])


def test_modules_and_functions_stay_short():
    for name, path in modules().items():
        text = path.read_text()
        assert text.count("\n") <= 600, f"{name}: {text.count(chr(10))} lines"
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                kernel = any("kernel" in ast.unparse(d) for d in node.decorator_list)
                length = node.end_lineno - node.lineno + 1
                assert kernel or length <= 80, f"{name}.{node.name}: {length} lines"


def test_every_module_with_logic_has_its_test_file():
    for path in PACKAGE.rglob("*.py"):
        if path.name == "__init__.py":
            continue
        tree = ast.parse(path.read_text())
        logic = any(
            isinstance(n, ast.FunctionDef)
            or (isinstance(n, ast.ClassDef) and any(isinstance(b, ast.FunctionDef) for b in n.body))
            for n in tree.body
        )
        rel = path.relative_to(PACKAGE)
        test = ROOT / "tests" / rel.parent / f"test_{rel.name}"
        assert not logic or test.is_file(), f"{rel} has no {test.relative_to(ROOT)}"


def test_the_numeric_cores_import_none_of_the_edges():
    for name, path in modules().items():
        if name.split(".")[1:2] and name.split(".")[1] in PURE:
            for node in ast.walk(ast.parse(path.read_text())):
                names = []
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and not node.level:
                    names = [node.module or ""]
                for imported in names:
                    assert imported.split(".")[0] not in EDGES, f"{name} imports {imported}"
                    assert not imported.startswith(
                        ("cfplan.sim", "cfplan.storage", "cfplan.stages")
                    ), f"{name} imports {imported}"
