"""The packages of ``src/morphevo`` import one way, down the flow of docs/architecture.md: a module imports
only from its own package or from a package on a lower layer, and no modules import each other in a
circle. Read from the source with ``ast`` (every import, those inside functions included)."""

import ast
from collections.abc import Iterator
from pathlib import Path

import morphevo

ROOT = Path(morphevo.__file__).parent

#: The top-level packages and modules, from the top of the flow down; those of one layer import none
#: of each other. ``morphevo`` is the package's own ``__init__`` (its version).
LAYERS: list[set[str]] = [
    {"cli"},
    {"job"},
    {"report"},
    {"goto"},
    {"steering"},
    {"analysis", "evolve", "render"},
    {"genome"},
    {"brain"},
    {"sim"},
    {"body"},
    {"store", "tomlfile"},
    {"files", "physics"},
    {"limits"},
    {"errors"},
    {"morphevo"},
]


def _module(path: Path) -> str:
    parts = ["morphevo", *path.relative_to(ROOT).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module(path): path for path in sorted(ROOT.rglob("*.py"))}


def _imports(path: Path, modules: dict[str, Path]) -> Iterator[str]:
    """The morphevo modules ``path`` imports (``from a import b`` is ``a.b`` where that is a module)."""
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path}: relative import"
            names = [f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in modules else node.module
                     for a in node.names]  # fmt: skip
        else:
            continue
        yield from (name for name in names if name == "morphevo" or name.startswith("morphevo."))


def _top(module: str) -> str:
    return module.split(".")[1] if "." in module else "morphevo"


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: set(_imports(path, modules)) - {name} for name, path in modules.items()}


def test_every_package_has_one_layer():
    tops = {_top(name) for name in _modules()}
    placed = [name for layer in LAYERS for name in layer]
    assert sorted(placed) == sorted(set(placed)), "a package on two layers"
    assert tops == set(placed), f"unplaced: {tops - set(placed)}, gone: {set(placed) - tops}"


def test_imports_go_down_the_layers():
    level = {name: i for i, layer in enumerate(LAYERS) for name in layer}
    upward = [
        f"{module} imports {target}"
        for module, targets in _graph().items()
        for target in targets
        if _top(target) != _top(module) and level[_top(target)] <= level[_top(module)]
    ]
    assert not upward


def test_no_import_cycle_between_modules():
    graph = _graph()
    done: set[str] = set()

    def visit(module: str, path: list[str]) -> None:
        if module in path:
            raise AssertionError(" -> ".join([*path[path.index(module) :], module]))
        if module in done or module not in graph:
            return
        for target in sorted(graph[module]):
            visit(target, [*path, module])
        done.add(module)

    for module in sorted(graph):
        visit(module, [])


def test_the_check_sees_an_upward_import(tmp_path):
    """The parser finds an import inside a function, so a lazy import up the flow would not pass."""
    source = tmp_path / "m.py"
    source.write_text("def f():\n    from morphevo.report.html import Table\n    import morphevo.cli\n")
    assert set(_imports(source, _modules())) == {"morphevo.report.html", "morphevo.cli"}
