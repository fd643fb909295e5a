"""The structure of the product: the import graph (one direction, no cycle, the planners free of learning and
PyBullet) and the package data a non-editable install carries."""
import runpy
import subprocess
import sys
from fnmatch import fnmatch
from pathlib import Path

import setuptools

from pipeline.core.sources import import_graph

ROOT = Path(__file__).resolve().parents[1]

#: the packages in layers, lowest first; a module may import only from its own package, and from packages
#: of lower layers. Siblings of one layer (learning and planning; the tools and the benchmarks) are
#: independent: neither imports the other. A name is a package or module and everything under it;
#: "=name" is that module alone.
LAYERS = {
    0: ("mocap_io",),
    1: ("=pipeline", "pipeline.core"),
    2: ("robots",),
    3: ("tasks",),
    4.1: ("pipeline.learning",),
    4.2: ("pipeline.planning",),
    5: ("pipeline.execution",),
    6: ("pipeline.outputs",),
    7: ("pipeline.plan_stage", "pipeline.placement", "pipeline.run"),
    8.1: ("pipeline.cli",),
    8.2: ("pipeline.benchmarks",),
}


def layer_of(module: str) -> float:
    """The layer of the longest prefix of ``module`` named in LAYERS."""
    best, depth = None, -1.0
    for layer, names in LAYERS.items():
        for n in names:
            exact = n.startswith("=")
            n = n.lstrip("=")
            hit = module == n or (not exact and module.startswith(n + "."))
            if hit and n.count(".") + 0.5 * exact > depth:
                best, depth = layer, n.count(".") + 0.5 * exact
    assert best is not None, f"{module} is in no layer: add it to LAYERS"
    return best


def _edges():
    """(importer, imported) for every import between project modules. Left out: a module's imports of its
    own parent packages, and of the packages above another module it imports (importing a submodule
    initializes its parents: that is neither a cycle nor a use of the package's names)."""
    g = import_graph(ROOT)
    edges = []
    for a, imported in g.items():
        for b in imported:
            implied = a.startswith(b + ".") or any(c.startswith(b + ".") for c in imported)
            if not implied:
                edges.append((a, b))
    return g, edges


def _cycles(g: dict, edges) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan, iteratively)."""
    succ = {m: [] for m in g}
    for a, b in edges:
        succ[a].append(b)
    index, low, on, stack, out, counter = {}, {}, set(), [], [], [0]
    for root in g:
        if root in index:
            continue
        work = [(root, iter(succ[root]))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        x = stack.pop()
                        on.discard(x)
                        comp.append(x)
                        if x == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
            elif w not in index:
                index[w] = low[w] = counter[0]
                counter[0] += 1
                stack.append(w)
                on.add(w)
                work.append((w, iter(succ[w])))
            elif w in on:
                low[v] = min(low[v], index[w])
    return out


def test_no_import_cycle():
    g, edges = _edges()
    assert _cycles(g, edges) == []


def test_the_cycle_check_finds_a_cycle():
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycles(g, [(x, y) for x, ys in g.items() for y in ys]) == [["a", "b", "c"]]


def _upward(edges) -> list[str]:
    """The imports that go up a layer, or sideways between two siblings of one layer."""
    return [f"{a} (layer {layer_of(a)}) imports {b} (layer {layer_of(b)})" for a, b in edges
            if layer_of(b) > layer_of(a) or (layer_of(a) != layer_of(b) and int(layer_of(a)) == int(layer_of(b)))]


def test_imports_go_one_way():
    _, edges = _edges()
    assert _upward(edges) == []


def test_the_layer_check_finds_a_planted_upward_import():
    _, edges = _edges()
    planted = [("robots.robot", "pipeline.learning.learn"), ("mocap_io.take", "pipeline.core.errors"),
               ("pipeline.planning.cbirrt", "pipeline.learning.guiding"), ("pipeline.cli.plan", "pipeline.benchmarks")]
    found = _upward(edges + planted)
    assert len(found) == len(planted) and all(a in f and b in f for (a, b), f in zip(planted, found))


def test_mocap_io_imports_nothing_of_the_project():
    _, edges = _edges()
    assert [(a, b) for a, b in edges if a.startswith("mocap_io") and not b.startswith("mocap_io")] == []


def test_the_planner_imports_without_learning_or_pybullet():
    code = ("import sys\n"
            "for m in ('filterpy', 'pybullet', 'pandas', 'polars', 'tasks', 'robots'): sys.modules[m] = None\n"
            "import pipeline.planning.cbirrt, pipeline.planning\n"
            "bad = [m for m in sys.modules if m.startswith(('pipeline.learning.learn', 'pipeline.learning.exploration', "
            "'pipeline.learning.demonstration'))]\n"
            "assert not bad, bad\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr


def _setup_kwargs() -> dict:
    """The keyword arguments setup.py passes to ``setuptools.setup``, without building anything."""
    seen = {}
    real = setuptools.setup
    setuptools.setup = lambda **kw: seen.update(kw)
    try:
        runpy.run_path(str(ROOT / "setup.py"))
    finally:
        setuptools.setup = real
    return seen


def test_every_data_file_of_the_packages_is_installed():
    """A non-editable install (``pip install .``) carries only the package data setup.py names: every file
    of the product packages that is not Python (robot files, templates, task files, models) must match."""
    kw = _setup_kwargs()
    tracked = subprocess.run(["git", "ls-files", "pipeline", "robots", "tasks", "mocap_io"], cwd=ROOT,
                             capture_output=True, text=True, check=True).stdout.split()
    missing = []
    for f in (Path(t) for t in tracked):
        if f.suffix == ".py":
            continue
        pkg = next((p for p in sorted(kw["packages"], key=len, reverse=True)
                    if f.parent.as_posix() == p.replace(".", "/") or
                    f.parent.as_posix().startswith(p.replace(".", "/") + "/")), None)
        rel = f.relative_to(pkg.replace(".", "/")).as_posix() if pkg else None
        if pkg is None or not any(fnmatch(rel, pat) for pat in kw["package_data"].get(pkg, [])):
            missing.append(f.as_posix())
    assert not missing, f"not in setup.py's package_data: {missing}"


def _product_files():
    for pkg in ("mocap_io", "robots", "tasks", "pipeline"):
        yield from sorted((ROOT / pkg).rglob("*.py"))


def test_no_product_module_is_over_400_lines_and_no_function_over_60():
    """A module does one job within ~400 lines, a function within 60 (the house style; split before)."""
    import ast

    long_modules, long_functions = [], []
    for f in _product_files():
        src = f.read_text(encoding="utf-8")
        rel = f.relative_to(ROOT).as_posix()
        if len(src.splitlines()) > 400:
            long_modules.append(f"{rel}: {len(src.splitlines())} lines")
        for node in ast.walk(ast.parse(src)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.end_lineno - node.lineno >= 60:
                long_functions.append(f"{rel}:{node.lineno} {node.name}: {node.end_lineno - node.lineno + 1} lines")
    assert long_modules == [] and long_functions == []


def test_every_product_module_says_what_it_exports():
    """Public names in ``__all__``: every product module that defines a public function or class lists them."""
    import ast

    missing = []
    for f in _product_files():
        tree = ast.parse(f.read_text(encoding="utf-8"))
        public = [n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef)) and not n.name.startswith("_")]
        has_all = any(isinstance(n, ast.Assign) and any(getattr(t, "id", "") == "__all__" for t in n.targets)
                      for n in tree.body)
        if public and not has_all and not f.match("*/cli/*.py"):
            missing.append(f.relative_to(ROOT).as_posix())
    assert missing == []
