"""The floors of the house, from every import in the source (function-level ones included, parsed, not run):
``common`` at the bottom, ``hsmm`` and ``dnn`` on it and not on each other, ``reports`` on top; no module
imports itself through others, and inside ``common`` and ``reports`` no two parts (their flat modules and
subpackages) import each other, however indirectly; lip geometry sits below the AAM, the corpora and the
lip-sync outputs; rooms stay small (code lines, not docstrings), and ``common`` keeps few flat modules."""

import ast
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("common", "hsmm", "dnn", "reports")
ALLOWED = {"common": set(), "hsmm": {"common"}, "dnn": {"common"}, "reports": {"common", "hsmm", "dnn"}}


def _modules():
    out = {}
    for pkg in PACKAGES:
        for f in (ROOT / pkg).rglob("*.py"):
            parts = list(f.relative_to(ROOT).with_suffix("").parts)
            init = parts[-1] == "__init__"
            out[".".join(parts[:-1] if init else parts)] = (f, init)
    return out


def _imports(mod, path, init):
    """``(line, imported name)`` of every import statement of a module, wherever it is."""
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = mod.split(".") if init else mod.split(".")[:-1]
                base = base[:len(base) - (node.level - 1)]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module
            yield node.lineno, name
            for a in node.names:
                yield node.lineno, f"{name}.{a.name}"


def test_each_package_imports_only_the_floors_below_it():
    bad = []
    for mod, (path, init) in _modules().items():
        top = mod.split(".")[0]
        for line, name in _imports(mod, path, init):
            other = name.split(".")[0]
            if other in PACKAGES and other != top and other not in ALLOWED[top]:
                bad.append(f"{path.relative_to(ROOT)}:{line}: {top} imports {name}")
    assert not bad, "\n".join(bad)


def _part(name, top="common"):
    """The part of ``top`` a module belongs to: its subpackage, or the module itself."""
    bits = name.split(".")
    return ".".join(bits[:2]) if len(bits) > 1 and bits[0] == top else None


def _part_edges(top: str) -> dict:
    mods = _modules()
    edges = defaultdict(set)
    for mod, (path, init) in mods.items():
        if _part(mod, top) is None:
            continue
        for _, name in _imports(mod, path, init):
            target = _part(name, top)
            if target is None:
                continue
            known = target in mods or any(m.startswith(target + ".") for m in mods)
            if known and target != _part(mod, top):
                edges[_part(mod, top)].add(target)
    return edges


def test_no_two_parts_of_common_import_each_other():
    edges = _part_edges("common")
    assert edges["common.aam"] >= {"common.lipsync"} and edges["common.corpus"] >= {"common.aam"}   # it sees them
    cycles = _cycles(edges)
    assert not cycles, "\n".join(cycles)


def test_no_two_parts_of_reports_import_each_other():
    """The circle there was (lipsync -> model_folder -> shipped -> both, every edge inside a function) would
    be found here: the lip-sync package imports the model-folder format, never the other way."""
    edges = _part_edges("reports")
    assert edges["reports.lipsync"] >= {"reports.model_folder"} and edges["reports.cli"] >= {"reports.lipsync"}
    assert "reports.lipsync" not in edges["reports.model_folder"]
    cycles = _cycles(edges)
    assert not cycles, "\n".join(cycles)


def test_no_module_imports_itself_through_others():
    mods = _modules()

    def resolve(name):                      # the module an imported dotted name is (or is inside)
        parts = name.split(".")
        return next((".".join(parts[:k]) for k in range(len(parts), 0, -1) if ".".join(parts[:k]) in mods), None)
    edges = defaultdict(set)
    for mod, (path, init) in mods.items():
        for _, name in _imports(mod, path, init):
            target = resolve(name)
            if target and target != mod and not mod.startswith(target + "."):     # (a package's own __init__)
                edges[mod].add(target)
    assert edges["reports.lipsync.batch"] >= {"reports.lipsync.timing"}           # it sees them
    cycles = _cycles(edges)
    assert not cycles, "\n".join(cycles)


def test_common_keeps_few_flat_modules():
    """A module that outgrows its size is split into a package named for its job, not into flat siblings."""
    flat = sorted(f.stem for f in (ROOT / "common").glob("*.py") if f.stem != "__init__")
    assert len(flat) <= 20, flat


def _cycles(edges) -> list[str]:
    """Every part that reaches itself through the import graph, with the way it does."""
    cycles = []
    for start in list(edges):
        seen, stack = set(), [(start, [start])]
        while stack:
            node, path = stack.pop()
            for nxt in edges.get(node, ()):
                if nxt == start:
                    cycles.append(" -> ".join(path + [start]))
                elif nxt not in seen:
                    seen.add(nxt)
                    stack.append((nxt, path + [nxt]))
    return sorted(set(cycles))


def test_the_cycle_finder_finds_the_cycle_there_was():
    """Before lip geometry moved out of the corpus package, the AAM imported it from there (inside a
    function) while the corpus cache imported the AAM."""
    was = {"common.aam": {"common.corpus", "common.errors"}, "common.corpus": {"common.aam"}}
    assert _cycles(was) == ["common.aam -> common.corpus -> common.aam", "common.corpus -> common.aam -> common.corpus"]
    assert _cycles({"common.aam": {"common.lipsync.geometry"}, "common.corpus": {"common.aam", "common.lipsync.geometry"}}) == []


def test_lip_geometry_is_below_the_aam_the_corpora_and_the_exports():
    mods = _modules()
    geometry = "common.lipsync.geometry"
    below = {name for _, name in _imports(geometry, *mods[geometry]) if name.startswith("common.")}
    assert below <= {"common.errors", "common.errors.LipSyncError"}, f"{geometry} imports {below}"
    users = {m for m, (p, i) in mods.items() for _, n in _imports(m, p, i) if n.startswith(geometry)}
    assert {"common.aam.building", "common.corpus.stats"} <= users


MAX_MODULE_LINES, MAX_FUNCTION_LINES = 500, 60
"""Code lines: a module's lines less its docstrings (module, class and function ones), a function's less its own."""
# functions longer than MAX_FUNCTION_LINES (docstrings not counted), each with why it stays one function
LONG_FUNCTIONS = {
    "reports/listen/server.py:create_app": "the study server's routes, closures over one study's state, each short",
    "reports/experiments/findings.py:_findings": "the paper's findings as data, one entry per claim",
    "common/labels/hts.py:context_fields": "HTS's context fields as data, one entry per field",
    "common/text/normalise.py:normalise": "one pass over the tokens, one branch per token class, in the order the "
                                     "rules must apply",
    "common/corpus/generic.py:import_folder": "one loop over a folder's utterances, each refusal naming its file",
    "common/labels/textgrid.py:parse_textgrid": "a line-by-line parser of both TextGrid layouts, errors naming "
                                                "the line",
    "hsmm/tree.py:grow": "the MDL tree-growing loop over the frontier",
}


def _docstring_lines(node) -> int:
    """The lines of a function's docstring: its documentation (Parameters, Returns, Examples) is not the length
    a reader has to hold in mind, so it does not count towards MAX_FUNCTION_LINES."""
    first = node.body[0]
    if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str):
        return first.end_lineno - first.lineno + 1
    return 0


def _lengths():
    modules, functions = {}, {}
    for pkg in PACKAGES:
        for f in (ROOT / pkg).rglob("*.py"):
            rel = f.relative_to(ROOT).as_posix()
            text = f.read_text(encoding="utf-8")
            tree = ast.parse(text)
            documented = [tree] + [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                                                ast.ClassDef))]
            modules[rel] = text.count("\n") - sum(_docstring_lines(n) for n in documented if n.body)
            for node in ast.walk(tree):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    functions[f"{rel}:{node.name}"] = node.end_lineno - node.lineno + 1 - _docstring_lines(node)
    return modules, functions


def test_no_module_over_500_code_lines_and_no_function_over_60_without_a_reason():
    modules, functions = _lengths()
    assert {m: n for m, n in modules.items() if n > MAX_MODULE_LINES} == {}
    long = {f: n for f, n in functions.items() if n > MAX_FUNCTION_LINES}
    assert sorted(set(long) - set(LONG_FUNCTIONS)) == [], "split these, or state why not in LONG_FUNCTIONS"
    assert sorted(set(LONG_FUNCTIONS) - set(long)) == [], "no longer long: take them out of LONG_FUNCTIONS"
