"""The rules of the house (docs/architecture.md), read from the source: no import cycle, no
import from a stage above a module's own, nothing imports the command line, each package says
what it holds and may import, and the numerics import neither PETSc nor MPI."""
import ast
import os
import subprocess
import sys

import pytest

SRC = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "src")
PACKAGE = os.path.join(SRC, "sph_slepc")

#: The stages from the bottom up: a module may import its own stage and those before it.
LAYERS = ["arguments", "runtime", "kernels", "particles", "operator", "theory", "solve", "output", "config",
          "pipeline", "api", "studies", "cli", "__main__"]
#: Leaves any stage may use.
ANYWHERE = {"sph_slepc", "arguments", "runtime"}
#: Modules that must import without petsc4py, slepc4py or mpi4py.
WITHOUT_PETSC = ["kernels", "particles", "operator", "theory", "theory.command", "solve.methods", "solve.plan",
                 "solve.scaling_model", "solve.preconditioners", "solve.memory", "solve.progress", "solve.warm", "config",
                 "output", "output.results", "output.plots", "output.report", "output.paraview", "output.compare",
                 "output.series", "arguments", "runtime", "api", "api.sets"]
SOLVER_STACK = ("petsc4py", "slepc4py", "mpi4py")


def _modules() -> dict:
    """{dotted name: path} of every module of the package."""
    out = {}
    for root, _, files in os.walk(PACKAGE):
        for f in files:
            if f.endswith(".py"):
                path = os.path.join(root, f)
                name = os.path.relpath(path, SRC)[:-3].replace(os.sep, ".")
                out[name[: -len(".__init__")] if name.endswith(".__init__") else name] = path
    return out


def _imports(name: str, path: str, modules: dict) -> set:
    """The package's modules that ``name`` imports (anywhere in the file, lazy imports included)."""
    is_package = path.endswith("__init__.py")
    found = set()
    for node in ast.walk(ast.parse(open(path).read())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")[: len(name.split(".")) - node.level + (1 if is_package else 0)]
                stem = ".".join(base + ([node.module] if node.module else []))
            else:
                stem = node.module or ""
            targets = [stem] + [f"{stem}.{a.name}" for a in node.names]
        else:
            continue
        for target in targets:
            while target and target not in modules:
                target = target.rpartition(".")[0]
            if target and target != name and not name.startswith(target + "."):
                found.add(target)
    return found


def _stage(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "sph_slepc"


@pytest.fixture(scope="module")
def graph():
    modules = _modules()
    return {m: _imports(m, p, modules) for m, p in modules.items()}


def test_every_module_belongs_to_a_stage(graph):
    stray = sorted(m for m in graph if _stage(m) not in LAYERS and m != "sph_slepc")
    assert not stray, f"modules outside the stages of LAYERS (add their stage to docs/architecture.md): {stray}"


def test_no_import_from_a_stage_above(graph):
    upward = []
    for module, targets in graph.items():
        if module == "sph_slepc":
            continue
        own = LAYERS.index(_stage(module))
        for target in targets:
            stage = _stage(target)
            if stage not in ANYWHERE and LAYERS.index(stage) > own:
                upward.append(f"{module} -> {target}")
    assert not upward, upward


def test_nothing_imports_the_command_line(graph):
    assert not [m for m, targets in graph.items() if "sph_slepc.cli" in targets and m != "sph_slepc.__main__"]


def test_no_import_cycle(graph):
    """Tarjan's strongly connected components of the module graph: all of size one."""
    index, low, stack, on, cycles = {}, {}, [], set(), []
    counter = [0]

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
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    assert not cycles, cycles


def test_at_most_six_modules_at_the_top():
    top = [f for f in os.listdir(PACKAGE) if f.endswith(".py") and f not in ("__init__.py", "__main__.py")]
    assert len(top) <= 6, sorted(top)


def test_every_package_says_what_it_holds_and_may_import():
    for root, _, files in os.walk(PACKAGE):
        if "__init__.py" in files and root != PACKAGE:
            doc = ast.get_docstring(ast.parse(open(os.path.join(root, "__init__.py")).read())) or ""
            assert "May import" in doc, f"{os.path.relpath(root, SRC)}/__init__.py: no 'May import:' in its docstring"


def test_petsc_is_imported_only_where_the_rules_allow(graph):
    """petsc4py, slepc4py, mpi4py appear in the source of solve/petsc, pipeline, api.runs (when a run
    starts), studies and cli alone."""
    allowed = ("sph_slepc.solve.petsc", "sph_slepc.pipeline", "sph_slepc.api.runs", "sph_slepc.studies", "sph_slepc.cli")
    offenders = []
    for module, path in _modules().items():
        if module.startswith(allowed):
            continue
        for node in ast.walk(ast.parse(open(path).read())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
            offenders += [f"{module}: {n}" for n in names if n.split(".")[0] in SOLVER_STACK]
    assert not offenders, offenders


@pytest.mark.skipif(int(os.environ.get("OMPI_COMM_WORLD_SIZE", "1")) > 1, reason="one fresh interpreter is enough")
def test_the_numerics_import_without_petsc_or_mpi():
    """A fresh interpreter imports them and holds none of the solver stack afterwards."""
    code = ("import sys\n" + "".join(f"import sph_slepc.{m}\n" for m in WITHOUT_PETSC)
            + f"print(sorted(m for m in sys.modules if m.split('.')[0] in {SOLVER_STACK!r}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
