"""The house keeps its layers: no import cycles, no module importing a layer above its own,
and function-local imports only where they defer an optional or heavy dependency.

Every ``import`` in the package is read with `ast`, function-local ones included
(`tqbot_drake.layers` lists the layers)."""

import ast
import re
from pathlib import Path

import pytest

from tqbot_drake.layers import LAYERS, layer_of

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "tqbot_drake"
# Third-party modules a function may import where it needs them: optional extras ([rl]) or
# heavy to load, needed by few commands — and pydrake, which the robot's computer lacks.
DEFERRABLE = {"torch", "ray", "serial", "matplotlib", "rsl_rl", "tensordict", "gymnasium",
              "cma", "pydot", "pydrake", "yourdfpy", "nbformat", "selenium", "mujoco"}


def _modules() -> dict:
    """module name under tqbot_drake → path (generated LCM types excluded)."""
    out = {}
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE).with_suffix("")
        if "lcmtypes" in rel.parts:
            continue
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _target(node, name: str, importer: str):
    """The tqbot_drake modules an import statement loads (submodules resolved)."""
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
    else:
        if node.level:
            base = importer.split(".")
            if not MODULES[importer].name == "__init__.py":
                base = base[:-1]
            base = base[:len(base) - node.level + 1]
            module = ".".join(["tqbot_drake", *base, *(node.module.split(".")
                                                       if node.module else [])])
        else:
            module = node.module or ""
        # `from package import submodule` loads the submodule (and the package's __init__,
        # which lives in the layer of what it exports); other names come from the module.
        subs = [f"{module}.{a.name}" for a in node.names]
        names = [n for n in subs if n.removeprefix("tqbot_drake").lstrip(".") in MODULES]
        if len(names) < len(subs):
            names.append(module)
    found = set()
    for full in names:
        if not full.startswith("tqbot_drake"):
            continue
        rel = full.removeprefix("tqbot_drake").lstrip(".")
        while rel and rel not in MODULES:
            rel = rel.rpartition(".")[0]
        if rel and "lcmtypes" not in full:
            found.add(rel)
        elif "lcmtypes" in full:
            found.add("wire.lcmtypes")
    return found


def _imports():
    """(importer, imported module, line, function-local?, statement) for every import."""
    rows = []
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text())
        local = set()
        for f in ast.walk(tree):
            if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef)):
                local |= {id(n) for n in ast.walk(f) if isinstance(n, (ast.Import,
                                                                        ast.ImportFrom))}
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                for target in _target(node, node, name):
                    if target != name:
                        rows.append((name, target, node.lineno, id(node) in local, node))
                if id(node) in local:
                    rows.append((name, None, node.lineno, True, node))
    return rows


IMPORTS = _imports()


def test_every_module_has_a_layer():
    for name in MODULES:
        layer_of(name)  # raises naming the module


def test_every_folder_is_one_layer():
    """A sub-package is one layer's folder: `LAYERS` names it by its wildcard alone (no
    module of a folder listed on its own, the way a module of another layer's folder would have
    to be), and every module found in it falls in that layer."""
    named = [(layer, p) for layer, patterns in LAYERS for p in patterns
             if "." in p and "*" not in p]
    assert not named, f"modules named inside a folder, not by the folder's wildcard: {named}"
    folders = {name.rpartition(".")[0] for name in MODULES if "." in name}
    for folder in folders:
        layers = {LAYERS[layer_of(m)][0] for m in MODULES
                  if m == folder or m.startswith(folder + ".")}
        assert len(layers) == 1, f"tqbot_drake/{folder.replace('.', '/')}/ mixes layers {layers}"


def test_no_module_imports_a_layer_above_its_own():
    upward = [f"tqbot_drake.{a} ({LAYERS[layer_of(a)][0]}) imports tqbot_drake.{b} "
              f"({LAYERS[layer_of(b)][0]}) at line {line}"
              for a, b, line, _, _ in IMPORTS if b is not None and b != "wire.lcmtypes"
              and layer_of(b) > layer_of(a)]
    assert not upward, "\n".join(upward)


def test_no_import_cycles():
    graph = {}
    for a, b, *_ in IMPORTS:
        if b is not None and b in MODULES:
            graph.setdefault(a, set()).add(b)
    cycles, state = [], {}

    def visit(node, path):
        state[node] = "open"
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                cycles.append(" → ".join(path[path.index(nxt):] + [nxt]))
            elif nxt not in state:
                visit(nxt, path + [nxt])
        state[node] = "done"

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


def _top_level_closure() -> dict:
    """module → the third-party top-level names it loads at import, transitively."""
    direct, internal = {}, {}
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text())
        third, inner = set(), set()
        for node in tree.body:
            nodes = [node] + ([n for n in ast.walk(node) if isinstance(n, (ast.Import,
                                                                            ast.ImportFrom))]
                              if isinstance(node, ast.Try) else [])
            for n in nodes:
                if isinstance(n, ast.Import):
                    third |= {a.name.split(".")[0] for a in n.names}
                elif isinstance(n, ast.ImportFrom) and not n.level:
                    third.add((n.module or "").split(".")[0])
                if isinstance(n, (ast.Import, ast.ImportFrom)):
                    inner |= _target(n, n, name)
        direct[name], internal[name] = third - {"tqbot_drake"}, inner - {name}
    closure = {}

    def load(name, seen=()):
        if name in closure:
            return closure[name]
        out = set(direct.get(name, ()))
        # Importing a.b.c first runs the packages' __init__ (a, a.b).
        parents = [".".join(name.split(".")[:k]) for k in range(len(name.split(".")))]
        for sub in [*internal.get(name, ()), *parents]:
            if sub not in seen and sub in MODULES:
                out |= load(sub, (*seen, name))
        closure[name] = out
        return out
    for name in MODULES:
        load(name)
    return closure


def test_function_local_imports_defer_a_heavy_dependency_and_say_why():
    """A function-local import loads something its module does not load at its top — an
    optional extra, a heavy library, or pydrake (which the on-robot modules must not load) —
    and a comment on its line or the line above the import block says why."""
    closure = _top_level_closure()
    problems = []
    for name, path in MODULES.items():
        lines = path.read_text().splitlines()
        tree = ast.parse("\n".join(lines))
        for f in [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef,
                                                                ast.AsyncFunctionDef))]:
            block_start = None
            for node in ast.walk(f):
                if not isinstance(node, (ast.Import, ast.ImportFrom)):
                    continue
                if isinstance(node, ast.Import):
                    roots = {a.name.split(".")[0] for a in node.names}
                    loads = set(roots)
                    inner = _target(node, node, name)
                else:
                    roots = {(node.module or "").split(".")[0]}
                    inner = _target(node, node, name)
                    loads = set(roots) - {"tqbot_drake"}
                for module in inner:
                    loads |= closure.get(module, set())
                heavy = (loads & DEFERRABLE) - closure[name]
                where = f"tqbot_drake.{name} line {node.lineno}"
                if not heavy:
                    problems.append(f"{where}: `{ast.unparse(node)}` defers nothing heavy: "
                                    "import it at the module's top")
                    continue
                # The reason: a comment on this line, or above the first import of its block.
                start = node.lineno - 1
                while start > 0 and re.match(r"\s*(from|import) ", lines[start - 1]):
                    start -= 1
                said = "#" in lines[node.lineno - 1] or (
                    start > 0 and lines[start - 1].strip().startswith("#")) or (
                    node.end_lineno and "#" in lines[node.end_lineno - 1])
                if not said and block_start != start:
                    problems.append(f"{where}: `{ast.unparse(node)}` (defers "
                                    f"{', '.join(sorted(heavy))}) needs a one-line reason")
                block_start = start if said else block_start
    assert not problems, f"{len(problems)} function-local imports:\n" + "\n".join(problems)


# What the robot's computer runs has no pydrake (HARDWARE_NOTES): the command line (for
# `tqbot bridge`) and the bridge's own modules must not load it at import.
DRAKE_FREE = ("cli", "commands", "commands.common", "commands.jobs", "commands.learning",
              "commands.learning_studies", "commands.studies", "commands.benches",
              "commands.robot", "hardware.bridge",
              "hardware.drivers", "hardware.safety", "wire", "wire.config", "wire.messages",
              "wire.a1_protocol", "wire.a1_emulator", "wire.lcmgen", "hardware.sim_driver",
              "errors", "atomic", "metrics", "cells")


@pytest.mark.parametrize("module", DRAKE_FREE)
def test_the_on_robot_modules_load_no_drake(module):
    closure = _top_level_closure()
    assert "pydrake" not in closure[module], f"tqbot_drake.{module} loads pydrake at import"


def test_readme_lists_the_layers_in_order():
    readme = (ROOT / "README.md").read_text()
    positions = [readme.find(f"**{name}**") for name, _ in LAYERS]
    assert all(p >= 0 for p in positions), [n for (n, _), p in zip(LAYERS, positions) if p < 0]
    assert positions == sorted(positions)


@pytest.mark.parametrize("module", ["tqbot_drake.rl.policy"])
def test_deployment_needs_no_training_code(module):
    """Loading the policy LeafSystem's module loads neither rsl-rl nor the trainers."""
    closure = _top_level_closure()
    name = module.removeprefix("tqbot_drake.")
    assert not closure[name] & {"rsl_rl", "tensordict", "ray", "cma"}
    internal = {b for a, b, _, _, _ in IMPORTS if a == name and b}
    assert not internal & {"rl.training", "rl.env", "rl.es", "rl.evaluate"}


def test_bench_imports_without_the_learning_extras():
    """`tqbot bench` on a base install (no torch, gymnasium, rsl-rl, cma): its module loads,
    and the learning figures are reported as not installed (CI runs the command itself in a
    clean venv without the extras)."""
    import subprocess
    import sys
    code = ("import sys\n"
            "for m in ('torch', 'gymnasium', 'rsl_rl', 'cma', 'tensordict', 'ray'):\n"
            "    sys.modules[m] = None\n"
            "import importlib.util\n"
            "real = importlib.util.find_spec\n"
            "importlib.util.find_spec = lambda name, *a: None if name in ('torch', "
            "'gymnasium', 'rsl_rl', 'cma') else real(name, *a)\n"
            "import tqbot_drake.bench as b\n"
            "print(b.learning_installed())\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, check=True).stdout.strip()
    assert out == "False"
