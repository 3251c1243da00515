"""Layers point one way: grasp_vision (vision) <- grasp_executor (planner) <- sim_bridge
(simulator), and no module of the three packages imports itself back through others.

Read from the source with ``ast``, so imports inside functions count as much as those at the
top of a module.
"""
import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
LAYERS = ('grasp_vision', 'grasp_executor', 'sim_bridge')  # each may import only earlier ones


def module_name(path: pathlib.Path) -> str:
    parts = path.relative_to(ROOT).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def imported(path: pathlib.Path, modules: set[str]) -> set[str]:
    """The project modules ``path`` imports (``from package import module`` counts the
    module; ``from module import name`` the module)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [f'{node.module}.{alias.name}' if f'{node.module}.{alias.name}' in modules
                     else node.module for alias in node.names]
        else:
            continue
        for name in names:
            while name and name not in modules:
                name = name.rpartition('.')[0]
            if name:
                found.add(name)
    return found


def graph() -> dict[str, set[str]]:
    paths = [p for layer in LAYERS for p in sorted((ROOT / layer).glob('*.py'))]
    modules = {module_name(p) for p in paths}
    return {module_name(p): imported(p, modules) - {module_name(p)} for p in paths}


def test_layers_point_one_way():
    wrong = sorted((module, target) for module, targets in graph().items()
                   for target in targets
                   if LAYERS.index(target.split('.')[0]) > LAYERS.index(module.split('.')[0]))
    assert not wrong, f'imports against the layers: {wrong}'


def cycle(edges: dict[str, set[str]]) -> list[str] | None:
    """One import cycle (its modules in order), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(module: str) -> list[str] | None:
        state[module] = 1
        path.append(module)
        for target in sorted(edges.get(module, ())):
            if state.get(target) == 1:
                return path[path.index(target):] + [target]
            if target not in state:
                found = visit(target)
                if found:
                    return found
        path.pop()
        state[module] = 2
        return None

    for module in sorted(edges):
        if module not in state:
            found = visit(module)
            if found:
                return found
    return None


def test_no_import_cycles():
    assert cycle(graph()) is None, ' -> '.join(cycle(graph()))


@pytest.mark.parametrize('edges, expected', [
    ({'a': {'b'}, 'b': {'c'}, 'c': set()}, None),
    ({'a': {'b'}, 'b': {'c'}, 'c': {'a'}}, ['a', 'b', 'c', 'a']),
    ({'a': {'b', 'c'}, 'b': set(), 'c': {'c2'}, 'c2': {'c'}}, ['c', 'c2', 'c']),
])
def test_cycle_finder_on_small_graphs(edges, expected):
    assert cycle(edges) == expected


def test_the_import_reader_sees_imports_inside_functions(tmp_path):
    source = tmp_path / 'probe.py'
    source.write_text('def f():\n    from sim_bridge import world\n    import grasp_vision.cli\n')
    assert imported(source, {'sim_bridge', 'sim_bridge.world', 'grasp_vision',
                             'grasp_vision.cli'}) == {'sim_bridge.world', 'grasp_vision.cli'}
