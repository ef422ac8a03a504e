"""The harness's layers import one way: the command line (harness/*.py: cli.py, cosim.py,
bench.py, __main__.py) -> studies and benchmark -> engines -> core.  Every module of harness/
is parsed (not imported) and the imports between harness modules, wherever they are (module
top, functions, relative ones), make a graph that must have no cycle and no import from a
lower layer to a higher one; no module of harness/ edits sys.path when it is imported; and no
two modules of harness/ share a name."""
import ast

import pytest

from conftest import ROOT

HARNESS = ROOT / "harness"
RANKS = {"core": 0, "engines": 1, "studies": 2, "benchmark": 2}
SCRIPTS = 3         # harness/cli.py, cosim.py, bench.py, __main__.py: the command line


def module_name(path):
    """harness/core/config.py -> harness.core.config; harness/engines/__init__.py ->
    harness.engines."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules():
    """{module name: path} of every Python file of harness/."""
    return {module_name(path): path for path in sorted(HARNESS.rglob("*.py"))}


def is_package(name, known):
    return any(other.startswith(name + ".") for other in known)


def imported(tree, name, known):
    """The harness modules that the module `name` imports, anywhere in its code."""
    package = name if is_package(name, known) else name.rpartition(".")[0]
    out = set()

    def add(target):
        # the longest prefix that is a module: harness.core.config.load_config -> its module
        while target and target not in known:
            target = target.rpartition(".")[0]
        if target:
            out.add(target)

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == "harness" or alias.name.startswith("harness."):
                    add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:                       # relative: from its own package up
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            if source != "harness" and not source.startswith("harness."):
                continue
            for alias in node.names:             # from harness.core import ssp: a module
                full = f"{source}.{alias.name}"
                add(full if full in known else source)
    out.discard(name)
    return out


def import_graph():
    known = modules()
    return {name: imported(ast.parse(path.read_text(), str(path)), name, known)
            for name, path in known.items()}


def rank(name):
    parts = name.split(".")
    if len(parts) >= 2 and parts[1] in RANKS:
        return RANKS[parts[1]]
    return SCRIPTS                               # harness itself, and the command scripts


def find_cycle(graph):
    """One cycle of `graph` ({node: set of nodes}) as [a, b, ..., a], or None."""
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = "done"
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def upward_imports(graph, rank_of=rank):
    """[(importer, imported)] where a lower layer imports a higher one."""
    return sorted((a, b) for a, targets in graph.items() for b in targets
                  if rank_of(a) < rank_of(b))


def top_level_path_edits(tree):
    """The lines of sys.path.insert/append/extend calls that run when the module is imported
    (outside any function; class bodies and if/try blocks at the top run too)."""
    lines = []

    def walk(node):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                continue
            if isinstance(child, ast.Call) and isinstance(child.func, ast.Attribute) and \
                    child.func.attr in ("insert", "append", "extend") and \
                    ast.unparse(child.func.value) == "sys.path":
                lines.append(child.lineno)
            walk(child)

    walk(tree)
    return lines


@pytest.fixture(scope="module")
def graph():
    return import_graph()


def test_the_graph_is_the_harness(graph):
    """Not empty, and it sees each kind of import: at the top, `from package import module`,
    and inside a function."""
    assert len(graph) >= 40 and sum(len(v) for v in graph.values()) >= 60
    assert "harness.core.observers" in graph["harness.cosim"]
    assert "harness.core.ssp" in graph["harness.core.config"]          # from harness.core import ssp
    assert "harness.studies.report" in graph["harness.studies.ablations"]
    assert "harness.cli" in graph["harness.__main__"]
    # make_engine imports each engine in its body
    assert {"harness.engines.master", "harness.engines.libcosim", "harness.engines.ecos",
            "harness.engines.reference", "harness.core.errors"} <= graph["harness.engines"]
    assert {rank(n) for n in graph} == {0, 1, 2, 3}


def test_no_cycle(graph):
    assert find_cycle(graph) is None, " -> ".join(find_cycle(graph))


def test_no_layer_imports_a_higher_one(graph):
    assert upward_imports(graph) == []


def test_no_module_edits_sys_path_when_imported():
    found = {name: lines for name, path in modules().items()
             if (lines := top_level_path_edits(ast.parse(path.read_text())))}
    assert found == {}


def test_the_mathematics_imports_nothing_of_the_harness():
    """t3nwr (fmu_src/t3nwr), the mathematics the harness runs, stands alone: it imports no
    module of the harness (the harness computes the figures of its runs)."""
    found = {}
    for path in sorted((ROOT / "fmu_src" / "t3nwr").rglob("*.py")):
        tree = ast.parse(path.read_text())
        names = [alias.name for node in ast.walk(tree) if isinstance(node, ast.Import)
                 for alias in node.names]
        names += [node.module for node in ast.walk(tree)
                  if isinstance(node, ast.ImportFrom) and not node.level and node.module]
        harness = [n for n in names if n == "harness" or n.startswith("harness.")]
        if harness:
            found[path.name] = harness
    assert found == {}


# ---- the checks can fail -----------------------------------------------------------------

def test_the_cycle_finder_finds_cycles():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    assert find_cycle({"a": {"b", "d"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c",
                                                                                 "a"]
    assert find_cycle({"a": {"a"}}) == ["a", "a"]
    assert find_cycle({"x": {"y"}, "y": set(), "p": {"q"}, "q": {"r"}, "r": {"q"}}) == \
        ["q", "r", "q"]


def test_an_upward_import_is_found():
    fake = {"harness.core.config": {"harness.studies.catalog"},
            "harness.studies.catalog": {"harness.core.config"},
            "harness.engines.master": {"harness.core.algorithm"},
            "harness.studies.runs": {"harness.benchmark.measure", "harness.engines.master"},
            "harness.engines.ecos": {"harness.cosim"}}
    assert upward_imports(fake) == [("harness.core.config", "harness.studies.catalog"),
                                    ("harness.engines.ecos", "harness.cosim")]
    assert find_cycle(fake) == ["harness.core.config", "harness.studies.catalog",
                                "harness.core.config"]


def test_imports_of_every_form_are_read():
    known = {"harness", "harness.core", "harness.core.errors", "harness.core.ssp",
             "harness.engines", "harness.engines.master", "harness.studies",
             "harness.studies.metrics", "harness.cosim"}
    source = """
import os, harness.core.errors
from harness.core import ssp
from . import master
from .. import cosim
from ..studies.metrics import late
def later():
    from harness.studies import metrics
    import harness.engines
"""
    got = imported(ast.parse(source), "harness.engines.reference", known)
    assert got == {"harness.core.errors", "harness.core.ssp", "harness.engines.master",
                   "harness.cosim", "harness.studies.metrics", "harness.engines"}


def test_a_sys_path_edit_at_import_time_is_found():
    source = """
import sys
sys.path.insert(0, "x")
if True:
    sys.path.append("y")
class C:
    sys.path.extend(["z"])
def f():
    sys.path.insert(0, "fine: only when called")
other.path.append(1)
"""
    assert top_level_path_edits(ast.parse(source)) == [3, 5, 7]


def test_no_module_name_is_used_twice():
    """A name of harness/ is one module's: no command script beside a study of its name (a
    study's command line is its module's main)."""
    names = {}
    for path in HARNESS.rglob("*.py"):
        if path.stem != "__init__":
            names.setdefault(path.stem, []).append(str(path.relative_to(HARNESS)))
    assert {name: paths for name, paths in names.items() if len(paths) > 1} == {}
