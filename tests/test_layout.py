"""The package's architecture, checked on its source: imports flow one way, from the base layer
(errors, units, checks) up to the command line, with no cycles.

Oracle: invariants of the source tree, read with the ``ast`` module (no import is executed).
Upward references are allowed only inside functions (the lazy ``.plot()`` of result objects and the
lazy model imports of the registry), never at module level.
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "spinopt"

# Layers from the bottom up: a module may import, at module level, only from its own layer or
# below. The public-API module (spinopt/__init__.py) is on top and imports lazily.
LAYERS = [
    {"_compat", "backend", "builds", "cache", "disturbances", "errors", "options", "status", "text", "progress", "units",
     "checks", "native", "quantity_grammar"},
    {"vehicle", "vehicle_reader", "distributions", "dispersions", "problem", "yaml_reader", "motors", "vehicle_forms",
     "trajectory_spec", "plausibility", "orbit_quantities"},
    {"models"},
    {"simulation"},
    {"montecarlo"},
    {"design"},
    {"study"},
    {"codegen", "plots"},
    {"cli", "cli_parser", "console"},
]
LAYER_OF = {name: i for i, layer in enumerate(LAYERS) for name in layer}


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        yield ".".join(parts), path


def _top_level_imports(path: Path, module: str):
    """(imported spinopt module, line) for every import at module level (not inside a function)."""
    return _imports(path, module, everywhere=False)


def _imports(path: Path, module: str, everywhere: bool):
    """(imported spinopt module, line) for every import at module level, or ``everywhere``."""
    tree = ast.parse(path.read_text())
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    for node in ([tree] if everywhere else tree.body):
        nodes = [node]
        if everywhere or isinstance(node, (ast.If, ast.Try)):  # e.g. TYPE_CHECKING or optional imports
            nodes = list(ast.walk(node))
        for n in nodes:
            if isinstance(n, ast.ImportFrom):
                if n.level:
                    base = package.split(".")
                    base = base[: len(base) - (n.level - 1)]
                    target = ".".join(base + ([n.module] if n.module else []))
                else:
                    target = n.module or ""
                names = [target] if n.module else [f"{target}.{a.name}" for a in n.names]
                for t in names:
                    if t.startswith("spinopt"):
                        yield t, n.lineno
            elif isinstance(n, ast.Import):
                for a in n.names:
                    if a.name.startswith("spinopt"):
                        yield a.name, n.lineno


def _component(module: str) -> str:
    """The layer component of a module: ``spinopt.models.linear`` -> ``models``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "spinopt"


def test_every_module_has_a_layer():
    """Invariant: each top-level module or subpackage of spinopt is placed in a layer."""
    names = {_component(m) for m, _ in _modules()} - {"spinopt"}
    assert names <= set(LAYER_OF), f"modules without a layer: {sorted(names - set(LAYER_OF))}"


def test_no_module_imports_a_layer_above_it():
    """Invariant: at module level, imports go down the layers (or stay within one)."""
    bad = []
    for module, path in _modules():
        comp = _component(module)
        if comp == "spinopt":
            continue
        for target, line in _top_level_imports(path, module):
            tcomp = _component(target)
            if tcomp in LAYER_OF and LAYER_OF[tcomp] > LAYER_OF[comp]:
                bad.append(f"{path.relative_to(PACKAGE.parent)}:{line} imports {target} "
                           f"(layer {LAYER_OF[tcomp]} above {comp}, layer {LAYER_OF[comp]})")
    assert not bad, "\n".join(bad)


def test_no_import_cycles_between_modules():
    """Invariant: the import graph between spinopt's modules has no cycle, counting the imports
    inside functions too (a lazy import still ties the two modules' designs together)."""
    modules = dict(_modules())
    graph = {m: set() for m in modules}
    for module, path in modules.items():
        for target, _ in _imports(path, module, everywhere=True):
            # "from .x import name" may name a module or an object in x: resolve to a module
            while target and target not in modules:
                target = target.rsplit(".", 1)[0] if "." in target else ""
            if target and target != module and not module.startswith(target + "."):
                graph[module].add(target)
    state, stack, cycles = {}, [], []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for t in graph[m]:
            if state.get(t) == "open":
                cycles.append(" -> ".join(stack[stack.index(t):] + [t]))
            elif t not in state:
                visit(t)
        stack.pop()
        state[m] = "done"

    for m in graph:
        if m not in state:
            visit(m)
    assert not cycles, "\n".join(cycles)


def test_public_api_does_not_shadow_modules():
    """Invariant: no public name of ``spinopt`` is also a module or subpackage of it (the old
    ``spinopt.export`` function hid the module of the same name)."""
    import spinopt

    modules = {p.stem for p in PACKAGE.glob("*.py")} | {p.name for p in PACKAGE.iterdir() if p.is_dir()}
    assert not set(spinopt.__all__) & modules


# A file past this many lines usually holds two concepts, and a function past this many lines of
# code two steps (docs/style: split by concept, not by halves).
MAX_FILE_LINES = 600
MAX_FUNCTION_CODE_LINES = 80


@pytest.mark.parametrize("module,path", list(_modules()), ids=[m for m, _ in _modules()])
def test_files_stay_small(module, path):
    """Invariant: no file of the package holds two concepts' worth of code."""
    assert len(path.read_text().splitlines()) <= MAX_FILE_LINES, module


def _code_lines(lines: list[str], node) -> int:
    """Lines of code of a function: not blank, not a comment, not its docstring."""
    doc = range(0)
    first = node.body[0]
    if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str):
        doc = range(first.lineno, first.end_lineno + 1)
    return sum(1 for i in range(node.lineno, node.end_lineno + 1)
               if i not in doc and lines[i - 1].strip() and not lines[i - 1].strip().startswith("#"))


@pytest.mark.parametrize("module,path", list(_modules()), ids=[m for m, _ in _modules()])
def test_functions_stay_short(module, path):
    """Invariant: no function of the package is longer than one step's worth of code."""
    text = path.read_text()
    lines = text.splitlines()
    long = [f"{node.name} (line {node.lineno}): {n} lines of code"
            for node in ast.walk(ast.parse(text)) if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            for n in [_code_lines(lines, node)] if n > MAX_FUNCTION_CODE_LINES]
    assert not long, f"{module}: " + "; ".join(long)


def test_option_sets_are_the_registry_names():
    """Invariant: the light option list the command line reads is the model registry's."""
    from spinopt import options
    from spinopt.models import MODEL_NAMES

    assert options.MODEL_NAMES == MODEL_NAMES
