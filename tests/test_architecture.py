"""The folder tree is the block diagram: no import cycles, arrows point down to
the physics, every module is in the layout table of ``docs/architecture.md``, no private
name is imported across modules, and the wheel's package list is the tree's."""
from __future__ import annotations

import ast
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "flexfmu"
PHYSICS = ("flexfmu.flight", "flexfmu.sensing")
#: what physics may import besides itself: the error type and the small helpers
BASE = ("flexfmu.errors", "flexfmu._checks", "flexfmu._toml", "flexfmu.thesis")


def _module_name(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _absolute(node: ast.ImportFrom, pkg: str) -> str:
    """The absolute module a ``from ... import`` in package ``pkg`` names (relative levels resolved)."""
    if not node.level:
        return node.module or ""
    base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(path: Path) -> set[str]:
    """Every flexfmu module ``path`` imports, at any depth of the file (lazy imports too)."""
    name = _module_name(path)
    pkg = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.startswith("flexfmu")}
        elif isinstance(node, ast.ImportFrom):
            mod = _absolute(node, pkg)
            if not mod.startswith("flexfmu"):
                continue
            for a in node.names:          # "from pkg import module" names a module
                sub = f"{mod}.{a.name}"
                out.add(sub if _exists(sub) else mod)
    out.discard(name)
    return out


def _exists(mod: str) -> bool:
    p = SRC.parent / Path(*mod.split("."))
    return p.with_suffix(".py").exists() or (p / "__init__.py").exists()


def _graph() -> dict[str, set[str]]:
    return {_module_name(p): _imports(p) for p in SRC.rglob("*.py")}


def test_no_import_cycles():
    g = _graph()
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(g.get(n, ())):
            if m not in g:
                continue
            if state.get(m) == 1:
                cycle = stack[stack.index(m):] + [m]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if m not in state:
                visit(m)
        stack.pop()
        state[n] = 2

    for n in sorted(g):
        if n not in state:
            visit(n)
    assert len(g) > 40        # the walk saw the whole package


def test_physics_imports_no_fmu_master_or_cli_code():
    g = _graph()
    physics = {n for n in g if n.startswith(PHYSICS)}
    assert {"flexfmu.flight.flexible", "flexfmu.sensing.hysteresis"} <= physics
    for n in sorted(physics):
        bad = {m for m in g[n] if not m.startswith(PHYSICS + BASE)}
        assert not bad, f"{n} imports {sorted(bad)}"


def test_the_fmu_layer_and_master_import_no_commands():
    g = _graph()
    for n, deps in g.items():
        if n.startswith(("flexfmu.fmu", "flexfmu.cosim", "flexfmu.flight", "flexfmu.sensing")):
            assert not any(m.startswith(("flexfmu.commands", "flexfmu.cli")) for m in deps), n


def test_wrappers_import_the_fmu_layer_first():
    """A wrapper that imports numpy/scipy (via the physics) before pythonfmu crashes a C host
    at interpreter finalisation (SIGSEGV in Py_FinalizeEx, seen with FlexibleAirframe in
    tests/test_c_host.py); pythonfmu first does not. So each wrapper imports flexfmu.fmu first."""
    for p in sorted((ROOT / "fmus").glob("*.py")):
        if p.name == "__init__.py":
            continue
        tree = ast.parse(p.read_text())
        first = next(n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom)))
        assert isinstance(first, ast.ImportFrom) and first.module.startswith("flexfmu.fmu."), p.name


LAYOUT_DOC = ROOT / "docs" / "architecture.md"


def test_layout_doc_lists_every_module():
    doc = LAYOUT_DOC.read_text()
    table = doc[doc.index("## Layout"):]
    table = table[: table.index("\n## ", 5)] if "\n## " in table[5:] else table
    missing = []
    for p in sorted(SRC.rglob("*.py")):
        if p.name == "__init__.py":
            continue
        if f"`{p.name}`" not in table and f"`{p.stem}`" not in table:
            missing.append(str(p.relative_to(SRC)))
    for p in sorted((ROOT / "fmus").glob("*.py")):
        if p.name != "__init__.py" and f"`{p.name}`" not in table:
            missing.append(f"fmus/{p.name}")
    assert not missing, f"docs/architecture.md layout table does not list {missing}"
    for d in sorted(q for q in SRC.iterdir() if (q / "__init__.py").exists()):
        assert f"`{d.name}/`" in table, d.name


def test_layout_doc_names_only_modules_that_exist():
    """A row naming a module that was renamed or removed is caught too (``name.py`` in backticks)."""
    import re
    doc = LAYOUT_DOC.read_text()
    table = doc[doc.index("## Layout"):]
    names = {p.name for p in SRC.rglob("*.py")} | {p.name for p in (ROOT / "fmus").glob("*.py")} \
        | {p.name for p in (ROOT / "orchestration").glob("*.py")}
    stale = sorted(set(re.findall(r"`([A-Za-z_][A-Za-z0-9_]*\.py)`", table)) - names)
    assert not stale, f"docs/architecture.md names modules that do not exist: {stale}"


#: private names (``_x``) still imported across modules: (importing module, "module.name") -> owner.
#: The lead empties this list at merge; a new private import across modules fails the test.
PRIVATE_IMPORTS_ALLOWED: dict = {}


def _private_imports(source: str, name: str, package: bool = False) -> set[tuple[str, str]]:
    """(name, "module.private") for every private name the module ``name`` (its ``source``)
    takes from another flexfmu module: ``from m import _x`` (a name, not a submodule) or
    ``m._x`` on an imported module."""
    pkg = name if package else name.rsplit(".", 1)[0]
    tree = ast.parse(source)
    modules, out = {}, set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            mod = _absolute(node, pkg)
            if not mod.startswith("flexfmu"):
                continue
            for a in node.names:
                if _exists(f"{mod}.{a.name}"):
                    modules[a.asname or a.name] = f"{mod}.{a.name}"
                elif a.name.startswith("_") and not a.name.startswith("__"):
                    out.add((name, f"{mod}.{a.name}"))
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("flexfmu"):
                    modules[a.asname or a.name.split(".")[0]] = a.name if a.asname else a.name.split(".")[0]
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
                and isinstance(node.value, ast.Name) and node.value.id in modules):
            out.add((name, f"{modules[node.value.id]}.{node.attr}"))
    return out


def test_no_private_name_imported_across_modules():
    files = [(p, _module_name(p)) for p in SRC.rglob("*.py")]
    files += [(p, f"{p.parent.name}/{p.name}") for d in ("fmus", "orchestration", "benchmarks")
              for p in (ROOT / d).glob("*.py")]
    found = set().union(*(_private_imports(p.read_text(), n, p.name == "__init__.py") for p, n in files))
    new = sorted(found - set(PRIVATE_IMPORTS_ALLOWED))
    assert not new, f"private names imported across modules (make them public): {new}"
    gone = sorted(set(PRIVATE_IMPORTS_ALLOWED) - found)
    assert not gone, f"allow-list entries no longer needed (remove them): {gone}"


def test_private_import_check_sees_both_forms():
    """The check above is not vacuous: both spellings of a private import are found, a
    private module (``_checks``) imported as a module is not a private name."""
    src = ("from flexfmu.sensing.beam import _hidden\nfrom flexfmu.sensing import beam\nbeam._other()\n"
           "from flexfmu import _checks\n_checks.array\nfrom . import beam as b\nb._third\n")
    got = _private_imports(src, "flexfmu.sensing.probe")
    assert got == {("flexfmu.sensing.probe", "flexfmu.sensing.beam._hidden"),
                   ("flexfmu.sensing.probe", "flexfmu.sensing.beam._other"),
                   ("flexfmu.sensing.probe", "flexfmu.sensing.beam._third")}


def test_pyproject_packages_are_the_tree():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    tree = {_module_name(p.parent / "__init__.py") for p in SRC.rglob("__init__.py")}
    mapped = set(cfg["package-dir"]) - {""}
    assert set(cfg["packages"]) == tree | mapped
    for pkg, folder in cfg["package-dir"].items():
        if pkg:
            assert (ROOT / folder / "__init__.py").exists(), folder
    for pkg, globs in cfg.get("package-data", {}).items():   # only package data that exists
        folder = ROOT / cfg["package-dir"].get(pkg, "src/" + pkg.replace(".", "/"))
        for g in globs:
            assert list(folder.glob(g)), f"{pkg}: {g} matches nothing"


#: the thesis numbers that must be written once (in flexfmu/thesis.py): value -> name there
THESIS_NUMBERS = {83.9: "K_MEASURED", 21.3: "FN_MEASURED", 0.1094: "LOGDEC_MEASURED",
                  0.606: "C_PRINTED", -104.8: "NOISE_DB", 288.48: "K_DESIGN2", 6209.0: "K_REQUIRED",
                  0.1542: "LEVER_TABLE61"}


def _literals(source: str) -> set[float]:
    out = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub) \
                and isinstance(node.operand, ast.Constant) and isinstance(node.operand.value, float):
            out.add(-node.operand.value)
        elif isinstance(node, ast.Constant) and isinstance(node.value, float):
            out.add(node.value)
    return out


def test_thesis_numbers_are_written_once():
    """83.9 and the other printed thesis numbers appear as a number only in flexfmu/thesis.py
    (text in docstrings and comments is free); the code takes them from there."""
    from flexfmu import thesis
    for value, name in THESIS_NUMBERS.items():
        assert getattr(thesis, name) == value and name in thesis.SOURCES
    files = [p for p in SRC.rglob("*.py") if p.name != "thesis.py"]
    files += list((ROOT / "fmus").glob("*.py")) + list((ROOT / "orchestration").glob("*.py"))
    found = sorted((str(p.relative_to(ROOT)), v) for p in files for v in _literals(p.read_text()) & set(THESIS_NUMBERS))
    assert not found, f"thesis numbers typed outside flexfmu/thesis.py: {found}"
    assert _literals("x = -104.8\ny = f(83.9)") == {104.8, -104.8, 83.9}


#: parameter ports still declared by hand in the FMU layer (not from a dataclass field through
#: flexfmu.fmu.codec): (file, port) -> why. None: every parameter port comes from a field.
HAND_DECLARED: dict = {}


def _hand_declared(source: str) -> set[str]:
    """The ports a module declares by hand as parameters: ``self.port(name, "parameter", ..)``,
    ``self.flag(name, ..)``, ``self.text(name, ..)`` (the name's source text)."""
    out = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) \
                and isinstance(node.func.value, ast.Name) and node.func.value.id == "self" and node.args:
            kind = node.func.attr
            second = node.args[1] if len(node.args) > 1 else None
            if kind in ("flag", "text") or (kind == "port" and isinstance(second, ast.Constant)
                                             and second.value == "parameter"):
                a = node.args[0]
                out.add(a.value if isinstance(a, ast.Constant) else ast.unparse(a))
    return out


def test_parameter_ports_come_from_dataclass_fields():
    """One home per parameter: the FMU layer declares its parameter ports from the dataclass
    fields (``codec.declare``), never by hand, except the listed ones; the check sees both forms."""
    assert _hand_declared('self.port("a", "parameter", "m", "d", 1.0)\nself.port("b", "input", "m", "d")\n'
                          'self.flag("c", "d", True)\nself.text(f"e{i}", "d", "")\n') == {"a", "c", "f'e{i}'"}
    found = set()
    for p in sorted((SRC / "fmu").glob("*.py")):
        if p.name in ("base.py", "codec.py"):
            continue
        found |= {(p.name, n) for n in _hand_declared(p.read_text())}
    for p in sorted((ROOT / "fmus").glob("*.py")):
        found |= {(f"fmus/{p.name}", n) for n in _hand_declared(p.read_text())}
    new = sorted(found - set(HAND_DECLARED))
    assert not new, f"parameter ports declared by hand (give them a dataclass field): {new}"
    gone = sorted(set(HAND_DECLARED) - found)
    assert not gone, f"HAND_DECLARED entries no longer needed (remove them): {gone}"


#: scripts still calling the command line, with their owner (the lead empties this at merge)
SCRIPTS_CALLING_THE_CLI: dict[str, str] = {}


def test_scripts_call_the_library_not_the_command_line():
    """Orchestration scripts and benchmarks use the library (``import flexfmu`` and the modules
    of docs/architecture.md), never ``flexfmu.cli`` or a command's internals."""
    bad = {}
    for d in ("orchestration", "benchmarks"):
        for p in sorted((ROOT / d).glob("*.py")):
            name = f"{d}/{p.name}"
            deps = set()
            for node in ast.walk(ast.parse(p.read_text())):
                if isinstance(node, ast.ImportFrom) and node.module:
                    deps |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
                elif isinstance(node, ast.Import):
                    deps |= {a.name for a in node.names}
            used = sorted(m for m in deps if m.startswith(("flexfmu.cli", "flexfmu.commands")))
            if used and name not in SCRIPTS_CALLING_THE_CLI:
                bad[name] = used
            if not used:
                assert name not in SCRIPTS_CALLING_THE_CLI, f"{name} no longer needs its exception"
    assert not bad, f"scripts importing the command line or a command: {bad}"


#: files that still choose the matplotlib backend themselves, with their owner (emptied at merge)
OWN_PLOT_SETUP: dict[str, str] = {}


def test_one_plotting_setup():
    """``matplotlib.use`` appears once, in flexfmu/plotting.py; everything else calls its ``pyplot()``."""
    files = list(SRC.rglob("*.py")) + [p for d in ("orchestration", "benchmarks", "fmus")
                                       for p in (ROOT / d).glob("*.py")]
    found = {str(p.relative_to(ROOT)) for p in files if "matplotlib.use(" in p.read_text()}
    assert found - set(OWN_PLOT_SETUP) == {"src/flexfmu/plotting.py"}
    assert set(OWN_PLOT_SETUP) <= found, "an allow-list entry is no longer needed: remove it"
