"""The import structure: layers, no cycles, viz a leaf, imports at the top.

Read from the source (ast), not by importing: every ``import`` and ``from ... import``
statement of every module counts, at module level or inside a function.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import railflex

ROOT = Path(railflex.__file__).parent

#: Each package (or top-level module) may import only those on lower levels; one level
#: holds packages that must not import each other.
LAYERS: dict[str, int] = {
    "errors": 0, "constants": 0, "linalg": 0, "version": 0,
    "files": 1, "compiled": 1, "numba_cache": 1,
    "flexbody": 2, "comfort": 2,
    "track": 3, "carbody": 3, "exchange": 3, "actuators": 3,
    "synthesis": 4, "mjcf": 4, "control": 4,
    "passengers": 5, "ride": 5, "viz": 5,
    "scenarios": 6,
    "tuning": 7, "fmi": 7,
    "cli": 8, "__main__": 9, "": 9,  # "": railflex/__init__.py, the curated public API
}
#: viz renders plain arrays and records: it imports nothing of railflex but these.
VIZ_MAY_IMPORT = {"viz", "errors", "constants", "comfort"}
#: command modules (``*cli``) are the command line: they stand on its layer whatever package
#: holds them, and import a command's implementation when the command runs (``railflex
#: --help`` and unrelated commands must not load MuJoCo, numba or matplotlib).


def _is_command(module: str) -> bool:
    return module.rsplit(".", 1)[-1].endswith("cli") or module == "railflex.__main__"


def _layer(module: str) -> int:
    return LAYERS["cli"] if _is_command(module) and module != "railflex.__main__" else LAYERS[_package(module)]


def _modules():
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT.parent).with_suffix("")
        name = ".".join(rel.parts)
        if name.endswith(".__init__"):
            name = name[: -len(".__init__")]
        yield name, path, ast.parse(path.read_text(encoding="utf-8"))


def _package(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def _imports(tree):
    """(module imported, node, at module level) for every railflex import."""
    top = {id(n) for n in tree.body}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "railflex":
                for a in node.names:
                    yield f"railflex.{a.name}", node, id(node) in top
            elif node.module.startswith("railflex."):
                yield node.module, node, id(node) in top
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("railflex"):
                    yield a.name, node, id(node) in top


MODULES = list(_modules())


def test_every_package_is_on_a_layer():
    assert {_package(m) for m, _, _ in MODULES} <= set(LAYERS)


def test_no_import_climbs_or_crosses_a_layer():
    bad = []
    for name, _, tree in MODULES:
        src = _package(name)
        for target, node, _ in _imports(tree):
            dst = _package(target)
            if dst != src and not _layer(target) < _layer(name):
                bad.append(f"{name}:{node.lineno} imports {target} (layer {_layer(target)} from layer {_layer(name)})")
    assert not bad, "\n".join(bad)


def test_viz_is_a_leaf_and_the_only_home_of_matplotlib():
    bad = []
    for name, _, tree in MODULES:
        pkg = _package(name)
        if pkg == "viz":
            bad += [f"{name}:{n.lineno} imports {t}" for t, n, _ in _imports(tree) if _package(t) not in VIZ_MAY_IMPORT]
        for node in ast.walk(tree):
            mods = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module] if isinstance(node, ast.ImportFrom) and node.module else []
            if pkg != "viz" and any(m.split(".")[0] == "matplotlib" for m in mods):
                bad.append(f"{name}:{node.lineno} imports matplotlib outside railflex.viz")
    assert not bad, "\n".join(bad)


def test_no_two_modules_import_each_other():
    graph = defaultdict(set)
    names = {m for m, _, _ in MODULES}
    for name, _, tree in MODULES:
        for target, _, _ in _imports(tree):
            # "from railflex.x import y" may name a submodule y
            for cand in (target, target.rsplit(".", 1)[0]):
                if cand in names and cand != name:
                    graph[name].add(cand)
                    break
    # strongly connected components (Tarjan) larger than one module are cycles
    index, low, stack, on, cycles, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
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
                cycles.append(sorted(comp))

    for v in sorted(names):
        if v not in index:
            visit(v)
    # a package's __init__ re-exporting its own modules is not a cycle of two modules
    cycles = [c for c in cycles if not all(m == _package_root(c[0]) or m.startswith(_package_root(c[0]) + ".")
                                           for m in c) or len(c) > 2 or not any(m.count(".") == 1 for m in c)]
    assert not cycles, "import cycles: " + "; ".join(" <-> ".join(c) for c in cycles)


def _package_root(module: str) -> str:
    return ".".join(module.split(".")[:2])


def test_cross_package_imports_stand_at_the_top_or_say_why():
    """A function-level import of another railflex package is allowed in command modules, or
    with the reason in a comment on its line or the line above (optional or heavy)."""
    bad = []
    for name, path, tree in MODULES:
        if _is_command(name):
            continue
        lines = path.read_text(encoding="utf-8").splitlines()
        for target, node, at_top in _imports(tree):
            if at_top or _package(target) == _package(name):
                continue
            here = lines[node.lineno - 1: node.end_lineno]
            above = lines[node.lineno - 2] if node.lineno > 1 else ""
            if not any("#" in line for line in here) and "#" not in above:
                bad.append(f"{name}:{node.lineno} imports {target} inside a function without a reason")
    assert not bad, "\n".join(bad)


def test_every_module_with_numba_disk_caching_guards_against_stale_kernels():
    """numba's cache checks only a function's own file; railflex.numba_cache extends the stamp
    by all compiled sources. It must be imported before the decorators of every module that
    caches (a module imported without it would install the plain locators for its functions)."""
    missing = []
    for name, path, tree in _modules():
        text = path.read_text(encoding="utf-8")
        if "cache=True" not in text or name == "railflex.numba_cache":
            continue
        first_def = min((n.lineno for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))),
                        default=10**9)
        ok = any(isinstance(n, ast.Import) and any(a.name == "railflex.numba_cache" for a in n.names)
                 and n.lineno < first_def for n in tree.body)
        if not ok:
            missing.append(name)
    assert missing == []


def test_numba_cache_stamp_covers_other_files(tmp_path, monkeypatch):
    """The stamp of a cached railflex function (the native callback core) carries the digest
    of all compiled sources, and that digest changes when another file (the force kernels)
    changes -- measured on a copy of the package."""
    import shutil

    import numba.core.caching as caching

    import railflex.numba_cache as nc
    from railflex.mjcf import native

    py_func = native._callback_core.py_func
    inst = next(i for i in (c.from_function(py_func, py_func.__code__.co_filename)
                            for c in caching.CacheImpl._locator_classes) if i is not None)
    assert type(inst).__name__.startswith("Railflex")
    assert inst.get_source_stamp()[1] == nc.sources_digest()
    copy = tmp_path / "railflex"
    shutil.copytree(ROOT, copy, ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    monkeypatch.setattr(nc, "_PACKAGE", copy)
    nc.sources_digest.cache_clear()
    try:
        before = nc.sources_digest()
        kernel_file = copy / "mjcf" / "kernel.py"
        kernel_file.write_text(kernel_file.read_text() + "\n# changed\n")
        nc.sources_digest.cache_clear()
        after_kernel = nc.sources_digest()
        assert after_kernel != before
        nc.sources_digest.cache_clear()
        (copy / "viz" / "__init__.py").write_text((copy / "viz" / "__init__.py").read_text() + "\n# plain\n")
        assert nc.sources_digest() == after_kernel  # files without compiled code do not count
    finally:
        monkeypatch.undo()
        nc.sources_digest.cache_clear()
