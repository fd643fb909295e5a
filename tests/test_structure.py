"""The structure of the product: the import graph (one direction, no cycle, the planners free of learning and
PyBullet) and the package data a non-editable install carries."""
import runpy
import subprocess
import sys
from fnmatch import fnmatch
from pathlib import Path

import setuptools

from pipeline.sources import import_graph

ROOT = Path(__file__).resolve().parents[1]

#: the layers, lowest first; a module may import only from its own layer and the ones below. The two
#: "4" layers (learning and planning) are independent: neither imports the other. A name is a module and
#: everything under it; "=name" is that module alone.
LAYERS = {
    0: ("=pipeline", "pipeline._quiet", "pipeline.errors", "pipeline.paths", "mocap_io.atomic", "mocap_io.transforms",
        "pipeline.tsr", "pipeline.sources", "pipeline.tables", "pipeline.convex", "pipeline.compliance",
        "pipeline.processes"),
    1: ("mocap_io", "pipeline.bullet"),
    2: ("robots",),
    3: ("tasks",),
    4.1: ("pipeline.demonstration", "pipeline.pose_constraint", "pipeline.guiding", "pipeline.segmentation",
          "pipeline.exploration", "pipeline.learning", "pipeline.reachability", "pipeline.plots"),
    4.2: ("pipeline.planning",),
    5: ("pipeline.plan_stage", "pipeline.placement", "pipeline.retiming", "pipeline.video", "pipeline.execution_video",
        "pipeline.execution", "pipeline.cache",
        "pipeline.html_report", "pipeline.tsr_export", "pipeline.recording"),
    6: ("pipeline.run",),
    7: ("pipeline.cli", "pipeline.benchmarks"),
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


def test_imports_go_one_way():
    _, edges = _edges()
    up = [f"{a} (layer {layer_of(a)}) imports {b} (layer {layer_of(b)})" for a, b in edges
          if layer_of(b) > layer_of(a) or {layer_of(a), layer_of(b)} == {4.1, 4.2}]
    assert up == []


def test_the_planner_imports_without_learning_or_pybullet():
    code = ("import sys\n"
            "for m in ('filterpy', 'pybullet', 'pandas', 'polars', 'tasks', 'robots'): sys.modules[m] = None\n"
            "import pipeline.planning.cbirrt, pipeline.planning\n"
            "bad = [m for m in sys.modules if m.startswith(('pipeline.learning', 'pipeline.exploration', "
            "'pipeline.demonstration'))]\n"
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
