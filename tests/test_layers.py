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
    assert {"pmcam.store", "pmcam.constraints", "pmcam.frames", "pmcam.machine", "pmcam.resolve.path",
            "pmcam.resolve.settings"} == got


def test_no_import_cycle_among_pmcams_modules():
    known = modules()
    graph = {name: imports(name, path, known) for name, path in known.items()}
    cycle = find_cycle(graph)
    assert cycle is None, " -> ".join(cycle)


@pytest.mark.parametrize("low, high", [
    ("pmcam.machine", "pmcam.constraints"),       # parsing a machine file is pure
    ("pmcam.io", "pmcam.report"),                 # atomic writing lives at the bottom
    ("pmcam.report", "pmcam.resolve.diagnostics"),  # reports build dictionaries, call no solver
    ("pmcam.resolve", "pmcam.timing"),
    ("pmcam.timing", "pmcam.log"),
], ids=["machine", "io", "report", "resolve", "timing"])
def test_a_lower_layer_never_reaches_a_higher_one(low, high):
    known = modules()
    graph = {name: imports(name, path, known) for name, path in known.items()}
    seen, todo = set(), [m for m in known if m == low or m.startswith(low + ".")]
    while todo:
        m = todo.pop()
        if m not in seen:
            seen.add(m)
            todo.extend(graph[m])
    assert high not in seen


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
