"""The package's layers (python/qddhand/__init__.py says which and why): every module's imports,
read from its source with ast at any depth (inside functions too, but not under ``if
TYPE_CHECKING:``), form a graph without loops in which no module imports from a layer above its
own, and only the backends and the files of CORE_ALLOWED import the compiled ``_core``. The
checker is tested on a small planted package too, so it cannot pass by finding nothing. Also
the sizes: no file over 700 lines, no function over 60 lines without a ``# long:`` reason. And
the tests mirror the layers: every test file of tests/python sits in the folder of the part it
exercises (TEST_FOLDERS), its file name unique among the tests (pytest imports them by name)."""

from __future__ import annotations

import ast
import textwrap
from pathlib import Path
from typing import Dict, List, Optional, Set

PACKAGE_DIR = Path(__file__).resolve().parents[3] / "python" / "qddhand"
TESTS_DIR = Path(__file__).resolve().parents[1]  # tests/python

#: Layer of each top-level part of the package, lowest first (a module's layer is its part's).
LAYERS: Dict[str, int] = {
    "api": 0,
    "backends": 1, "world": 1,
    "recording": 2, "calibration": 2,
    "library": 3,
    "studies": 4,
    "thesis": 5,
    "bench": 6,
    "tools": 7,
    "": 8, "_moved": 8,  # qddhand/__init__.py names the public API; _moved.py the old paths
}

#: The modules outside backends/ that import _core, and why each must.
CORE_ALLOWED: Dict[str, str] = {
    "qddhand": "qh.core is the compiled module, a public name",
    "qddhand.api.config": "HandConfig subclasses the C++ HandConfigBase: the description type IS the C++ one",
    "qddhand.api.schema": "the schema, the faults and the telemetry flags ARE the C++ tables",
    "qddhand.api.core": "the one gateway for the layers above: the core maths (kinematics, "
                        "transmission, impedance law, link inertials) and the C++ types the API names",
}

#: The folders of tests/python: each a part of LAYERS, named as the part is (a test goes with
#: the part it exercises; one that checks a layer's behaviour on every backend goes with the
#: backends), "core" for the compiled bindings (_core) and "package" for the package as a whole
#: (its root "": the public names, the layering, the former paths, the documents and examples).
TEST_FOLDERS: Dict[str, str] = {part: part for part in LAYERS if part and not part.startswith("_")}
TEST_FOLDERS.update(core="_core", package="")

MAX_FILE_LINES = 700
MAX_FUNCTION_LINES = 60


def _is_type_checking(node: ast.If) -> bool:
    t = node.test
    return (isinstance(t, ast.Name) and t.id == "TYPE_CHECKING") or \
        (isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST) -> List[ast.stmt]:
    """Every import statement at any depth, but those only a type checker runs."""
    found: List[ast.stmt] = []

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                for other in child.orelse:
                    visit_one(other)
                continue
            visit_one(child)

    def visit_one(node: ast.AST) -> None:
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            found.append(node)
        visit(node)

    visit(tree)
    return found


def modules(root: Path, package: str) -> Dict[str, Path]:
    """Dotted module name -> file, for every .py file under ``root`` (the package ``package``)."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = [package, *path.relative_to(root).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def import_graph(root: Path, package: str) -> Dict[str, Set[str]]:
    """Module -> the package's modules it imports (``<package>._core`` included; a name that
    is neither a module of the package nor _core stays as written, so it shows up)."""
    mods = modules(root, package)
    known = set(mods) | {f"{package}._core"}
    graph: Dict[str, Set[str]] = {}
    for name, path in mods.items():
        base = name if path.name == "__init__.py" else name.rpartition(".")[0]
        deps: Set[str] = set()
        for node in _imports(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                deps.update(a.name for a in node.names if a.name.split(".")[0] == package)
                continue
            if node.level:
                parts = base.split(".")
                parts = parts[:len(parts) - node.level + 1]
                target = ".".join(parts + ([node.module] if node.module else []))
            elif (node.module or "").split(".")[0] == package:
                target = node.module
            else:
                continue
            for a in node.names:
                sub = f"{target}.{a.name}"
                deps.add(sub if sub in known else target)
        deps.discard(name)
        graph[name] = deps
    return graph


def layer_of(module: str, package: str) -> Optional[int]:
    part = module[len(package) + 1:].split(".")[0] if module != package else ""
    return LAYERS.get(part)


def cycles(graph: Dict[str, Set[str]]) -> List[List[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: Dict[str, int] = {}
    low: Dict[str, int] = {}
    stack: List[str] = []
    on: Set[str] = set()
    out: List[List[str]] = []

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in graph:
                continue
            if w not in index:
                strong(w)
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

    for v in graph:
        if v not in index:
            strong(v)
    return out


def problems(root: Path, package: str, core_allowed: Dict[str, str]) -> List[str]:
    """Everything that breaks the layering, one line each (empty: none)."""
    graph = import_graph(root, package)
    core = f"{package}._core"
    out = [f"import loop: {' <-> '.join(c)}" for c in cycles(graph)]
    for mod, deps in sorted(graph.items()):
        mine = layer_of(mod, package)
        if mine is None:
            out.append(f"{mod}: in no layer (add its folder to LAYERS)")
            continue
        for dep in sorted(deps):
            if dep == core:
                if not (mod.startswith(f"{package}.backends.") or mod in core_allowed):
                    out.append(f"{mod} imports _core outside the backends")
                continue
            if dep not in graph:
                out.append(f"{mod} imports {dep}, which is no module of the package "
                           "(a former path? use the new one)")
                continue
            theirs = layer_of(dep, package)
            if theirs is not None and theirs > mine:
                out.append(f"{mod} (layer {mine}) imports {dep} (layer {theirs}, above)")
    return out


def test_the_package_keeps_its_layers():
    assert problems(PACKAGE_DIR, "qddhand", CORE_ALLOWED) == []


def test_few_files_outside_the_backends_import_core():
    graph = import_graph(PACKAGE_DIR, "qddhand")
    outside = {m for m, deps in graph.items()
               if "qddhand._core" in deps and not m.startswith("qddhand.backends.")}
    assert outside == set(CORE_ALLOWED) and len(CORE_ALLOWED) <= 4


def _plant(tmp_path: Path, files: Dict[str, str]) -> Path:
    root = tmp_path / "pkg"
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    return root


def test_the_checker_finds_planted_violations(tmp_path):
    root = _plant(tmp_path, {
        "__init__.py": "from .api import hand\n",
        "api/__init__.py": "",
        "api/hand.py": """
            from typing import TYPE_CHECKING
            if TYPE_CHECKING:
                from ..recording import rec  # a type checker's only: allowed
            def simulated():
                from ..backends.sim import Sim  # inside a function: still an import
                return Sim()
            """,
        "backends/__init__.py": "",
        "backends/sim.py": "from .. import _core\nfrom ..api import hand\nSim = object\n",
        "recording/__init__.py": "",
        "recording/rec.py": "from .. import _core\nfrom ..api.hand import simulated\n",
        "library/__init__.py": "",
        "library/a.py": "import pkg.library.b\n",
        "library/b.py": "from . import a\nfrom ..oldname import thing\n",
        "misc/__init__.py": "",
    })
    found = problems(root, "pkg", {})
    assert "pkg.api.hand (layer 0) imports pkg.backends.sim (layer 1, above)" in found
    assert not any("pkg.recording" in p and "api.hand (layer 0)" in p for p in found)
    assert "pkg.recording.rec imports _core outside the backends" in found
    assert not any(p.startswith("pkg.backends.sim imports _core") for p in found)
    assert "import loop: pkg.library.a <-> pkg.library.b" in found
    assert "import loop: pkg.api.hand <-> pkg.backends.sim" in found
    assert any(p.startswith("pkg.library.b imports pkg.oldname") for p in found)
    assert "pkg.misc: in no layer (add its folder to LAYERS)" in found
    assert problems(root, "pkg", {"pkg.recording.rec": "planted"}).count(
        "pkg.recording.rec imports _core outside the backends") == 0


def _long_functions(path: Path) -> List[str]:
    """Functions over MAX_FUNCTION_LINES without a ``# long: <reason>`` on their def line, the
    line above it or the line below it, as ``<file>:<line> <name>``."""
    lines = path.read_text().splitlines()
    out = []
    for node in ast.walk(ast.parse("\n".join(lines))):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            if node.end_lineno - node.lineno + 1 <= MAX_FUNCTION_LINES:
                continue
            first = node.decorator_list[0].lineno if node.decorator_list else node.lineno
            near = lines[max(0, first - 2):node.body[0].lineno]
            if not any("# long:" in s for s in near):
                out.append(f"{path.name}:{node.lineno} {node.name}")
    return out


def test_file_and_function_sizes():
    big = [f"{p.relative_to(PACKAGE_DIR)}: {n} lines" for p in PACKAGE_DIR.rglob("*.py")
           if (n := len(p.read_text().splitlines())) > MAX_FILE_LINES]
    assert big == []
    assert [f"{p.parent.name}/{f}" for p in sorted(PACKAGE_DIR.rglob("*.py"))
            for f in _long_functions(p)] == []


def test_the_size_check_sees_a_long_function(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES + 1))
    plain = tmp_path / "plain.py"
    plain.write_text(f"def f():\n{body}\n")
    reasoned = tmp_path / "reasoned.py"
    reasoned.write_text(f"def f():  # long: a planted reason\n{body}\n")
    assert _long_functions(plain) == ["plain.py:1 f"] and _long_functions(reasoned) == []


def layout_problems(tests: Path, folders: Dict[str, str]) -> List[str]:
    """Test files of ``tests``/python outside a folder of ``folders`` (or deeper), and test file
    names used twice anywhere under ``tests`` (pytest's default import needs them unique)."""
    out = []
    seen: Dict[str, Path] = {}
    for path in sorted(tests.rglob("test_*.py")):
        rel = path.relative_to(tests)
        if rel.parts[0] == "python" and (len(rel.parts) != 3 or rel.parts[1] not in folders):
            out.append(f"{rel}: in no layer's folder of python/ ({', '.join(sorted(folders))})")
        if path.name in seen:
            out.append(f"{rel}: the same name as {seen[path.name]}")
        seen.setdefault(path.name, rel)
    return out


def test_the_tests_mirror_the_layers():
    assert all(part in ("", "_core") or (PACKAGE_DIR / part).is_dir()
               for part in TEST_FOLDERS.values())
    assert len(list(TESTS_DIR.rglob("test_*.py"))) > len(TEST_FOLDERS)
    assert layout_problems(TESTS_DIR.parent, TEST_FOLDERS) == []


def test_the_layout_check_finds_planted_misplacements(tmp_path):
    for rel in ("python/api/test_a.py", "python/test_top.py", "python/misc/test_b.py",
                "python/api/deep/test_c.py", "python/_helpers.py", "hil/test_a.py"):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text("")
    rule = "in no layer's folder of python/ (api)"
    assert layout_problems(tmp_path, {"api": "api"}) == [
        f"python/api/deep/test_c.py: {rule}",
        "python/api/test_a.py: the same name as hil/test_a.py",
        f"python/misc/test_b.py: {rule}",
        f"python/test_top.py: {rule}"]
