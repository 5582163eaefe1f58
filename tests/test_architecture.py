"""The house's rules, read from the code's own imports (docs/architecture.md).

Domains in dependency order: an import may point at its own domain or one before it in
:data:`ORDER`, never after it; the module graph has no cycle; libsumo/traci are imported in ``sim``
alone and matplotlib in ``plots`` alone.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import comc_sim

PACKAGE = Path(comc_sim.__file__).resolve().parent

ORDER = ("config", "planner", "corridor", "controllers", "sim", "plots", "experiments", "cli")
"""The domains, lowest first (docs/architecture.md)."""

MAX_TOP_LEVEL_ENTRIES = 9
"""``src/comc_sim/`` entries: the front door, the shared config loader and the seven domains."""

MAX_MODULE_LINES = 450


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def is_module(name: str) -> bool:
    rel = Path(*name.split(".")[1:]) if "." in name else Path()
    return (PACKAGE / rel).with_suffix(".py").is_file() or (PACKAGE / rel / "__init__.py").is_file()


def imports_of(path: Path) -> list[tuple[str, int, bool]]:
    """(imported comc_sim module, line, at module level) for every import in the file."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: list[tuple[str, int, bool]] = []
    tree = ast.parse(path.read_text(), str(path))
    top = {id(node) for node in tree.body}
    for node in ast.walk(tree):
        dynamic = dynamic_import(node)
        if dynamic and dynamic.startswith("comc_sim"):
            found.append((dynamic, node.lineno, False))
        if isinstance(node, ast.Import):
            found += [
                (a.name, node.lineno, id(node) in top) for a in node.names if a.name.startswith("comc_sim")
            ]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, *([node.module] if node.module else [])])
            if not base.startswith("comc_sim"):
                continue
            subs = [f"{base}.{a.name}" for a in node.names if is_module(f"{base}.{a.name}")]
            # ``from pkg import submodule`` depends on the submodule, not on what pkg/__init__ does
            targets = subs if len(subs) == len(node.names) else [base, *subs]
            found += [(t, node.lineno, id(node) in top) for t in targets]
    return found


def dynamic_import(node: ast.AST) -> str | None:
    """The module of ``importlib.import_module("...")`` or ``__import__("...")`` with a constant name."""
    if not isinstance(node, ast.Call) or not node.args or not isinstance(node.args[0], ast.Constant):
        return None
    func = node.func
    name = func.attr if isinstance(func, ast.Attribute) else func.id if isinstance(func, ast.Name) else ""
    value = node.args[0].value
    return value if name in {"import_module", "__import__"} and isinstance(value, str) else None


def domain_of(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


MODULES = sorted(p for p in PACKAGE.rglob("*.py") if "data" not in p.relative_to(PACKAGE).parts)


def test_every_module_belongs_to_a_domain() -> None:
    strays = [
        module_name(p)
        for p in MODULES
        if module_name(p) != "comc_sim" and domain_of(module_name(p)) not in ORDER
    ]
    assert strays == []


@pytest.mark.parametrize("path", MODULES, ids=lambda p: module_name(p))
def test_imports_point_down_the_domain_order(path: Path) -> None:
    own = module_name(path)
    if own == "comc_sim":
        return  # the front door: every domain, inside its functions (checked below)
    rank = ORDER.index(domain_of(own))
    upward = [
        f"{own}:{line} imports {target}"
        for target, line, _ in imports_of(path)
        if target == "comc_sim" or ORDER.index(domain_of(target)) > rank
    ]
    assert upward == []


def test_the_front_door_imports_nothing_at_import_time() -> None:
    """``import comc_sim`` stays light and has no side effect: its entry points import on call."""
    eager = [f"line {line}: {t}" for t, line, top in imports_of(PACKAGE / "__init__.py") if top]
    assert eager == []
    code = "import sys, comc_sim; print(sorted(m for m in sys.modules if m.split('.')[0] in HEAVY))"
    heavy = "HEAVY = {'comc_sim', 'numpy', 'pandas', 'pyarrow', 'libsumo', 'traci', 'matplotlib'}\n"
    done = subprocess.run([sys.executable, "-c", heavy + code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "['comc_sim']"


def test_the_module_graph_has_no_cycle() -> None:
    graph = {module_name(p): {t for t, _, _ in imports_of(p)} for p in MODULES}
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(node: str, trail: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                cycles.append([*trail[trail.index(nxt) :], nxt])
            elif nxt not in state:
                visit(nxt, [*trail, nxt])
        state[node] = 2

    for module in sorted(graph):
        if module not in state:
            visit(module, [module])
    assert cycles == []


def third_party_importers(prefixes: tuple[str, ...]) -> set[str]:
    found = set()
    for path in MODULES:
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module or ""]
            names += [dynamic] if (dynamic := dynamic_import(node)) else []
            if any(n == p or n.startswith(p + ".") for n in names for p in prefixes):
                found.add(domain_of(module_name(path)))
    return found


def test_only_sim_imports_libsumo_and_traci() -> None:
    assert third_party_importers(("libsumo", "traci")) == {"sim"}


def test_only_plots_imports_matplotlib() -> None:
    assert third_party_importers(("matplotlib",)) == {"plots"}


def test_the_package_root_holds_the_domains_only() -> None:
    entries = sorted(p.name for p in PACKAGE.iterdir() if p.name not in {"__pycache__", "data"})
    assert len(entries) <= MAX_TOP_LEVEL_ENTRIES, entries
    assert set(entries) == {"__init__.py", "config.py", *[d for d in ORDER if d != "config"]}


@pytest.mark.parametrize("path", MODULES, ids=lambda p: module_name(p))
def test_modules_are_short_and_say_what_they_hold(path: Path) -> None:
    text = path.read_text()
    assert len(text.splitlines()) <= MAX_MODULE_LINES
    assert ast.get_docstring(ast.parse(text)), f"{module_name(path)} has no docstring"
