"""The library's layers: no import cycle among pmcam's modules (lazy imports inside
functions included, since a lazy import is how a cycle hides), no click in the library,
and the log written through mcap's public API only."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).parent.parent / "pmcam"


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def imports(name: str, path: Path, known) -> set:
    """pmcam modules that module ``name`` imports anywhere in its source."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name in known}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([node.module] if node.module else []))
            for alias in node.names:
                target = f"{base}.{alias.name}"
                out.add(target if target in known else base)
    return {m for m in out if m in known and m != name}


def find_cycle(graph: dict):
    """A list of modules forming a cycle, or None (depth-first search)."""
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        stack.pop()
        state[node] = "done"
        return None
    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_the_walker_finds_a_cycle_when_there_is_one():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None


def test_relative_imports_resolve_to_modules():
    known = modules()
    got = imports("pmcam.resolve.grid", known["pmcam.resolve.grid"], known)
    assert {"pmcam.files.arrays", "pmcam.machine.constraints", "pmcam.machine.frames", "pmcam.machine.model", "pmcam.resolve.path",
            "pmcam.resolve.settings"} == got


def test_no_import_cycle_among_pmcams_modules():
    known = modules()
    graph = {name: imports(name, path, known) for name, path in known.items()}
    cycle = find_cycle(graph)
    assert cycle is None, " -> ".join(cycle)


# The layers, lowest first: a module imports only from its own package and the layers below.
LAYERS = [
    ("pmcam.errors", "pmcam.files", "pmcam.batch"),   # plumbing: errors, files and arrays, executors
    ("pmcam.machine",),                               # the machine file, model, kinematics, constraints
    ("pmcam.toolpath",),                              # the readers
    ("pmcam.resolve",),                               # the centre-limb and torsion choice
    ("pmcam.timing",),                                # cuts and moves in time
    ("pmcam.workspace",),                             # the paper's workspace analysis
    ("pmcam.log",),                                   # MCAP logs
    ("pmcam.export",),                                # the forms controllers play
    ("pmcam.placement",),                             # what pmcam setup does
    ("pmcam.report",),                                # tables, JSON reports, pictures
    ("pmcam.jobs",),                                  # what one command runs
]


def layer_of(module: str) -> int:
    for level, names in enumerate(LAYERS):
        if any(module == n or module.startswith(n + ".") for n in names):
            return level
    raise AssertionError(f"{module} is in no layer")


def package_of(module: str) -> str:
    return ".".join(module.split(".")[:2])


def test_every_module_is_in_a_layer_and_no_top_level_module_but_errors():
    known = modules()
    for name in known:
        layer_of(name) if name != "pmcam" else None
    top = sorted(p.name for p in PACKAGE.glob("*.py"))
    assert top == ["__init__.py", "errors.py"]


def test_no_module_climbs_to_a_higher_layer():
    known = modules()
    climbs = []
    for name, path in known.items():
        if name == "pmcam":
            continue
        for target in imports(name, path, known):
            if target != "pmcam" and package_of(target) != package_of(name) and layer_of(target) > layer_of(name):
                climbs.append(f"{name} -> {target}")
    assert climbs == []


def test_the_walker_sees_a_climb():
    assert layer_of("pmcam.jobs.plan") > layer_of("pmcam.machine.model")
    with pytest.raises(AssertionError, match="in no layer"):
        layer_of("pmcam.utils")


def test_package_faces_only_re_export():
    """Every __init__.py is a short face: a docstring, imports and __all__ (under 40 lines)."""
    for path in PACKAGE.rglob("__init__.py"):
        text = path.read_text()
        assert len(text.splitlines()) < 40, path
        for node in ast.parse(text).body:
            ok = isinstance(node, (ast.Import, ast.ImportFrom)) or (
                isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)) or (
                isinstance(node, ast.Assign) and [t.id for t in node.targets] in (["__all__"], ["__version__"]))
            assert ok, f"{path}:{node.lineno}: a face does no work"


def test_no_function_over_60_lines_and_no_module_over_400():
    for path in list(PACKAGE.rglob("*.py")) + list((PACKAGE.parent / "cli").rglob("*.py")):
        text = path.read_text()
        assert len(text.splitlines()) <= 400, path
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                assert node.end_lineno - node.lineno + 1 <= 60, f"{path}:{node.lineno}: {node.name}"


def test_the_library_never_imports_click():
    for path in PACKAGE.rglob("*.py"):
        tree = ast.parse(path.read_text())
        names = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        names |= {(n.module or "").split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
        assert "click" not in names, path


def test_the_log_uses_only_mcaps_public_api():
    for path in (PACKAGE / "log").rglob("*.py"):
        text = path.read_text()
        assert "_Writer__" not in text and "mcap.opcode" not in text and "mcap.records" not in text, path


def test_the_install_lists_every_subpackage():
    """setuptools installs only the packages pyproject.toml names: a subpackage left out
    imports from a checkout but not from ``pip install .`` (pmcam.resolve was missing)."""
    import tomllib
    root = Path(__file__).parent.parent
    listed = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    found = sorted(".".join(p.parent.relative_to(root).parts) for p in (root / "pmcam").rglob("__init__.py"))
    assert sorted(n for n in listed if n.startswith("pmcam.") or n == "pmcam") == found
    assert "pmcam_cli" in listed
