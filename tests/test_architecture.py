"""The shape of the package: folders in layers, no import cycle, small files, text rules.

Each top-level package of ``ctrl_plugin`` has a layer (:data:`LAYERS`); a module may import
its own package and packages of lower layers only (imports inside functions count too).
"""
import ast
import re
from collections import defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / 'ctrl_plugin'

#: package → layer: a module may import only from its own package or a lower layer
LAYERS = {
    'utils': 0, 'compat': 0, 'version': 0,
    'geometry': 1,
    'structures': 2,
    'sequences': 3, 'tracking': 3, 'postprocess': 3, 'track_database': 3,
    'simulation': 4, 'datasets': 4, 'models': 4, 'evaluation': 4, 'engine': 4,
    'visualization': 5,
    'apis': 6,
    '': 7,  # ctrl_plugin/__init__.py
}
MAX_LINES = 400


def modules() -> dict:
    """Module name → path of every module of the package."""
    out = {}
    for path in PACKAGE.rglob('*.py'):
        parts = path.relative_to(REPO).with_suffix('').parts
        if parts[-1] == '__init__':
            parts = parts[:-1]
        out['.'.join(parts)] = path
    return out


def import_edges(mods: dict) -> dict:
    """Module → the package modules it imports (anywhere in its body)."""
    edges = defaultdict(set)
    for name, path in mods.items():
        package = name if path.name == '__init__.py' else name.rsplit('.', 1)[0]
        for node in ast.walk(ast.parse(path.read_text())):
            targets = []
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split('.')[:len(package.split('.')) - node.level + 1]
                    mod = '.'.join(base + ([node.module] if node.module else []))
                else:
                    mod = node.module or ''
                for alias in node.names:  # `from . import x` imports the module x
                    sub = f'{mod}.{alias.name}'
                    targets.append(sub if sub in mods else mod)
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            edges[name].update(t for t in targets if t in mods and t != name)
    return edges


def layer_of(module: str) -> str:
    parts = module.split('.')
    return parts[1] if len(parts) > 1 else ''


def test_every_package_has_a_layer():
    mods = modules()
    assert {layer_of(m) for m in mods} <= set(LAYERS), sorted(
        {layer_of(m) for m in mods} - set(LAYERS))


def test_no_module_imports_from_a_layer_above_or_beside_its_own():
    mods = modules()
    bad = [f'{a} -> {b}' for a, targets in import_edges(mods).items() for b in targets
           if layer_of(a) != layer_of(b) and LAYERS[layer_of(b)] >= LAYERS[layer_of(a)]]
    assert not bad, bad


def test_import_graph_is_acyclic():
    mods = modules()
    edges = import_edges(mods)
    # a package's __init__ re-exporting its modules is not a cycle of the design
    graph = {m: {t for t in ts if not m.startswith(t + '.')} for m, ts in edges.items()}
    state, cycles = {}, []

    def visit(m, stack):
        state[m] = 1
        stack.append(m)
        for t in graph.get(m, ()):
            if state.get(t) == 1:
                cycles.append(stack[stack.index(t):] + [t])
            elif t not in state:
                visit(t, stack)
        stack.pop()
        state[m] = 2

    for m in sorted(mods):
        if m not in state:
            visit(m, [])
    assert not cycles, cycles


def test_no_file_over_the_line_limit():
    long = {str(p.relative_to(REPO)): n for p in PACKAGE.rglob('*.py')
            if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not long, long


def test_no_issue_numbers_and_class_names_written_once():
    texts = [p for d in ('ctrl_plugin', 'configs') for p in (REPO / d).rglob('*.py')]
    texts.append(REPO / 'README.md')
    hits = [str(p.relative_to(REPO)) for p in texts
            if re.search(r'issue[ -]?#?[0-9]', p.read_text(), re.IGNORECASE)]
    assert not hits, hits
    spelled = [str(p.relative_to(REPO)) for p in PACKAGE.rglob('*.py')
               if re.search(r"""\(['"]Car['"], ['"]Pedestrian['"], ['"]Cyclist['"]\)""",
                            p.read_text())]
    assert spelled == ['ctrl_plugin/structures/sequence.py'], spelled


def test_readme_is_a_short_user_guide():
    lines = (REPO / 'README.md').read_text().splitlines()
    assert len(lines) <= 250, len(lines)
    headings = [ln for ln in lines if ln.startswith('## ')]
    for needed in ('Install', 'Label your own sequences', 'Train and test', 'Configs',
                   'Results', 'Citation'):
        assert any(needed.lower() in h.lower() for h in headings), (needed, headings)
