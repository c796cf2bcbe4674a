"""The package's shape: layer folders importing only downward, no circle of imports, and the
house limits on functions (docs/architecture.md)."""
import ast
from pathlib import Path

import networkx as nx

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "ergoshort"
# bottom to top: a module may import from its own layer and the layers before it
LAYERS = ("core", "knowledge", "io", "evaluation", "training", "decoding", "generation", "apps")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path) -> set[str]:
    """The package modules (or packages) a file imports, lazily or not."""
    name, is_package = module_name(path), path.name == "__init__.py"
    here = name.split(".") if is_package else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = ".".join(here[:len(here) - node.level + 1] + [node.module or ""]).strip(".") if node.level \
                else node.module or ""
            if base.split(".")[0] == "ergoshort":
                found |= {f"{base}.{a.name}" if (PACKAGE.parent / f"{base}.{a.name}".replace(".", "/")).exists()
                          or (PACKAGE.parent / (f"{base}.{a.name}".replace(".", "/") + ".py")).exists() else base
                          for a in node.names}
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "ergoshort"}
    return found - {name}


def layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else None


def graph() -> nx.DiGraph:
    g = nx.DiGraph()
    for path in PACKAGE.rglob("*.py"):
        g.add_node(module_name(path))
        for target in imports(path):
            g.add_edge(module_name(path), target)
    return g


def test_every_module_lives_in_a_layer_folder():
    loose = [module_name(p) for p in PACKAGE.glob("*.py") if p.stem not in ("__init__", "__main__")]
    assert not loose, f"modules outside the layer folders: {loose}"
    assert {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()} == set(LAYERS)


def test_imports_run_downward():
    upward = [f"{a} -> {b}" for a, b in graph().edges
              if layer(a) and layer(b) and LAYERS.index(layer(b)) > LAYERS.index(layer(a))]
    assert not upward, "imports running up a layer:\n" + "\n".join(sorted(upward))


def test_no_circle_of_module_imports():
    g = graph()
    # a package's __init__ re-exporting its modules is not a circle of ideas: count modules only
    g.remove_nodes_from([n for n in list(g) if (PACKAGE.parent / n.replace(".", "/") / "__init__.py").exists()])
    cycles = list(nx.simple_cycles(g))
    assert not cycles, f"circles of imports: {cycles[:5]}"


def functions():
    for folder in ("ergoshort", "data_prep"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    yield path.relative_to(ROOT), node


def test_no_function_over_60_lines():
    long = [f"{p}:{n.lineno} {n.name} ({n.end_lineno - n.lineno + 1} lines)" for p, n in functions()
            if n.end_lineno - n.lineno + 1 > 60]
    assert not long, "\n".join(long)


def test_no_public_function_takes_more_than_8_parameters():
    def count(a: ast.arguments) -> int:
        names = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs]
        return len(names) - (names[:1] in (["self"], ["cls"])) + bool(a.vararg) + bool(a.kwarg)
    wide = [f"{p}:{n.lineno} {n.name} ({count(n.args)})" for p, n in functions()
            if not n.name.startswith("_") and count(n.args) > 8]
    assert not wide, "\n".join(wide)


def test_the_public_api_is_at_the_top_and_calls_the_layers():
    import ergoshort
    from ergoshort.apps.outlines import demo_prompts
    from ergoshort.evaluation.metrics import evaluate
    from ergoshort.generation.generate import GenerateConfig, generate
    model = ergoshort.load_pretrained("ce")
    prompts = demo_prompts()[:2]
    top = ergoshort.generate(model, prompts, decoding="constrained", progress=False)
    typed = generate(model, prompts, GenerateConfig(decoding="constrained", progress=False))
    assert [r.plan for r in top] == [r.plan for r in typed] and all(r.plan is not None for r in top)
    assert ergoshort.evaluate([r.plan for r in top]).as_dict() == evaluate([r.plan for r in typed]).as_dict()
    assert ergoshort.FloorPlan is top[0].plan.__class__


def test_the_command_line_is_a_module_per_command():
    from ergoshort.apps.cli import COMMANDS
    folder = PACKAGE / "apps" / "cli"
    sizes = {p.name: len(p.read_text().splitlines()) for p in folder.glob("*.py")}
    assert max(sizes.values()) <= 200, sizes
    modules = {p.stem for p in folder.glob("*.py")} - {"__init__", "common", "options"}
    assert {name.replace("-", "_") for name in COMMANDS} == modules
