"""
The layers' arrows point down: core <- ros <- tools, and nothing else.

``core`` imports the standard library, numpy and scipy only (no rclpy, no message types, no
imaging or plotting library, no other layer); ``ros`` imports core but never tools;
``tools`` imports core and, from the ROS layer, only its client, the parameter schema
(``ros.client``, ``ros.parameters``, ``ros.descriptors``) and the map publisher's process
(``ros.map_publisher``: the ``map_publisher`` executable lives in tools, where maps are read
from files, and hands its loader to the ROS side, which reads no files). Every import
statement counts, those inside functions included.
"""

import ast
from pathlib import Path
import sys

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / 'apf_dwa_planner'
STDLIB = set(sys.stdlib_module_names)

RULES = {
    'core': {'third_party': {'numpy', 'scipy'}, 'layers': {'core'}, 'ros_modules': set()},
    'ros': {'third_party': {'numpy', 'yaml', 'rclpy', 'ament_index_python',
                            'builtin_interfaces', 'diagnostic_msgs', 'geometry_msgs',
                            'nav_msgs', 'rcl_interfaces', 'std_msgs', 'std_srvs',
                            'visualization_msgs'},
            'layers': {'core', 'ros'}, 'ros_modules': None},
    'tools': {'third_party': {'numpy', 'yaml', 'matplotlib', 'PIL', 'ament_index_python'},
              'layers': {'core', 'tools', 'ros'},
              'ros_modules': {'client', 'parameters', 'descriptors', 'map_publisher'}},
}


def imports(path):
    """Every module named by an import statement of a file (relative ones resolved)."""
    tree = ast.parse(path.read_text(), str(path))
    package = '.'.join(path.relative_to(PACKAGE.parent).with_suffix('').parts[:-1])
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name
        elif isinstance(node, ast.ImportFrom):
            module = node.module.split('.') if node.module else []
            if node.level:
                parts = package.split('.')
                module = parts[:len(parts) - node.level + 1] + module
            for alias in node.names:                  # a name may be a module
                yield '.'.join(module + [alias.name])


def problems(layer):
    rule = RULES[layer]
    found = []
    for path in sorted((PACKAGE / layer).rglob('*.py')):
        for name in imports(path):
            top = name.split('.')[0]
            where = f'{path.relative_to(PACKAGE.parent)} imports {name}'
            if top in STDLIB or top == '__future__':
                continue
            if top != 'apf_dwa_planner':
                if top not in rule['third_party']:
                    found.append(where)
                continue
            parts = name.split('.')
            if len(parts) < 2 or parts[1] not in rule['layers']:
                found.append(where)
            elif parts[1] == 'ros' and rule['ros_modules'] is not None and (
                    len(parts) < 3 or parts[2] not in rule['ros_modules']):
                found.append(where)
    return found


@pytest.mark.parametrize('layer', sorted(RULES))
def test_imports_point_down(layer):
    assert problems(layer) == []


def test_every_module_lives_in_a_layer():
    """Apart from the package's own __init__, every module is in core/, ros/ or tools/."""
    loose = [p.name for p in PACKAGE.glob('*.py') if p.name != '__init__.py']
    assert loose == []
    assert {p.name for p in PACKAGE.iterdir() if p.is_dir() and p.name != '__pycache__'} \
        >= set(RULES)


def test_the_checker_sees_a_wrong_arrow(tmp_path, monkeypatch):
    """
    The test can fail: a core module that imports rclpy, Pillow or the ROS layer is reported.

    numpy and scipy (``ndimage``, as the distance transform does) pass.
    """
    fake = tmp_path / 'apf_dwa_planner'
    (fake / 'core').mkdir(parents=True)
    (fake / 'core' / 'bad.py').write_text(
        'import rclpy\nimport numpy as np\nfrom scipy import ndimage\nfrom PIL import Image\n'
        '\n\ndef f():\n    from apf_dwa_planner.ros import node\n'
        '    from ..tools import cli\n')
    monkeypatch.setattr(sys.modules[__name__], 'PACKAGE', fake)
    assert problems('core') == [
        'apf_dwa_planner/core/bad.py imports rclpy',
        'apf_dwa_planner/core/bad.py imports PIL.Image',
        'apf_dwa_planner/core/bad.py imports apf_dwa_planner.ros.node',
        'apf_dwa_planner/core/bad.py imports apf_dwa_planner.tools.cli',
    ]
