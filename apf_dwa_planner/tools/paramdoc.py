"""
Generate ``config/planner.yaml``, the README's parameter table and ``doc/parameters.md``.

The schema is :data:`apf_dwa_planner.ros.parameters.ALL_PARAMETERS`: the core's rows (one per
:class:`~apf_dwa_planner.core.PlannerConfig` field) and the node's own. The constraints
column is the same text ``ros2 param describe`` shows
(:func:`apf_dwa_planner.ros.descriptors.constraints_text`). ``test/ros/test_parameters.py``
checks that the files are up to date. The README holds a compact table (name, type, default,
unit) and ``doc/parameters.md`` the full one (constraints and descriptions too). Regenerate
them with::

    python -m apf_dwa_planner.tools.paramdoc --yaml > config/planner.yaml
    python -m apf_dwa_planner.tools.paramdoc --markdown   # the full table
    python -m apf_dwa_planner.tools.paramdoc --update .   # all three, in place
"""

from __future__ import annotations

import argparse
import os
import sys
import textwrap
from typing import Optional, Sequence

from apf_dwa_planner.core import ParameterSpec
from apf_dwa_planner.ros.descriptors import constraints_text
from apf_dwa_planner.ros.descriptors import format_number
from apf_dwa_planner.ros.parameters import ALL_PARAMETERS
from apf_dwa_planner.ros.parameters import NODE_NAME
from apf_dwa_planner.tools.scenes import ParameterValue

README_BEGIN = '<!-- parameters:begin -->'
"""The line after which the README's parameter table starts."""
README_END = '<!-- parameters:end -->'
"""The line before which the README's parameter table ends."""


def yaml_scalar(spec: ParameterSpec, value: ParameterValue) -> str:
    """
    Format a value as a YAML scalar or flow list of the row's type.

    Doubles always carry a decimal point (``5.0``, ``1.0e-05``) so that both ROS's
    params-file parser and PyYAML read them as floats.

    Parameters
    ----------
    spec : ParameterSpec
        The row.
    value : bool, int, float, str or sequence of float
        The value.

    Returns
    -------
    str
        YAML text.

    """
    def double(v: float) -> str:
        text = repr(float(v))
        mantissa, _, exponent = text.partition('e')
        if '.' not in mantissa and mantissa.lstrip('-').isdigit():
            mantissa += '.0'
        return mantissa + ('e' + exponent if exponent else '')

    if spec.kind == 'bool':
        return 'true' if value else 'false'
    if isinstance(value, (tuple, list)):
        return '[' + ', '.join(double(v) for v in value) + ']'
    if spec.kind == 'string' or isinstance(value, str):
        return "'" + str(value).replace("'", "''") + "'"
    if spec.kind == 'integer':
        return str(int(value))
    return double(value)


def _comment(spec: ParameterSpec) -> str:
    """One-line YAML comment: description, unit and constraints."""
    unit = f' [{spec.unit}]' if spec.unit else ''
    constraints = constraints_text(spec)
    return f'{spec.description}{unit}' + (f'. {spec.kind}: {constraints}' if constraints
                                          else f'. {spec.kind}')


def yaml_text() -> str:
    """
    Content of ``config/planner.yaml``: every parameter at its default, commented.

    Returns
    -------
    str
        A ROS 2 params file for the node ``apf_dwa_planner``.

    """
    lines = [
        f'# Parameters of the {NODE_NAME} node, every one at its default.',
        '# Generated from the schema by `python -m apf_dwa_planner.tools.paramdoc --yaml`;',
        '# edit apf_dwa_planner/{core/config.py,ros/parameters.py}, not this file.',
        f'# Use: ros2 run {NODE_NAME} planner --ros-args --params-file config/planner.yaml',
        f'{NODE_NAME}:',
        '  ros__parameters:',
    ]
    for spec in ALL_PARAMETERS:
        lines.extend('    # ' + line for line in textwrap.wrap(_comment(spec), width=89))
        lines.append(f'    {spec.name}: {yaml_scalar(spec, spec.default)}')
    return '\n'.join(lines) + '\n'


def _markdown_default(spec: ParameterSpec) -> str:
    """Format the default value as shown in the README table."""
    if spec.kind == 'double_array':
        return '`[' + ', '.join(format_number(v) for v in spec.default) + ']`'
    if spec.kind == 'bool':
        return '`true`' if spec.default else '`false`'
    if spec.kind == 'string':
        return f'`{spec.default}`'
    return f'`{format_number(spec.default, spec.kind == "integer")}`'


def markdown_table() -> str:
    """
    Build the README's parameter table (Markdown), one row per parameter.

    Returns
    -------
    str
        A table with name, type, default, unit, constraints and description.

    """
    def cell(text: str) -> str:
        return text.replace('|', '\\|')

    lines = [
        '| Parameter | Type | Default | Unit | Constraints | Description |',
        '|---|---|---|---|---|---|',
    ]
    for spec in ALL_PARAMETERS:
        constraints = constraints_text(spec, with_unit=False)
        lines.append('| ' + ' | '.join([
            f'`{spec.name}`', spec.kind, _markdown_default(spec), cell(spec.unit or '-'),
            cell(constraints or '-'), cell(spec.description)]) + ' |')
    return '\n'.join(lines) + '\n'


def compact_table() -> str:
    """
    Build the README's compact parameter table: name, type, default and unit.

    Returns
    -------
    str
        The table, then a line that points to ``doc/parameters.md``.

    """
    lines = ['| Parameter | Type | Default | Unit |', '|---|---|---|---|']
    for spec in ALL_PARAMETERS:
        unit = (spec.unit or '-').replace('|', '\\|')
        lines.append(f'| `{spec.name}` | {spec.kind} | {_markdown_default(spec)} | {unit} |')
    return '\n'.join(lines) + '\n'


PARAMETERS_PAGE = os.path.join('doc', 'parameters.md')
"""The page with the full table, relative to the repository."""


def parameters_page() -> str:
    """Return ``doc/parameters.md``: a short introduction and the full table."""
    return ('# Parameters of the `apf_dwa_planner` node\n\n'
            'Generated from the one parameter schema (`apf_dwa_planner/ros/parameters.py`, '
            'whose planning rows are the fields of `apf_dwa_planner.core.PlannerConfig`) by '
            '`python -m apf_dwa_planner.tools.paramdoc --update .`, which writes '
            "`config/planner.yaml` and the README's compact table too; a test fails when they "
            'drift. The constraints are what `ros2 param describe /apf_dwa_planner NAME` '
            'shows. A `ros2 param set` is validated whole and applied at once to the next '
            'plan, or rejected with a reason that changes nothing.\n\n' + markdown_table())


def replace_readme_block(text: str, table: Optional[str] = None) -> str:
    """
    Put the parameter table between the README's marker lines.

    Parameters
    ----------
    text : str
        README content holding the lines :data:`README_BEGIN` and :data:`README_END`.
    table : str, optional
        The table; :func:`compact_table` by default.

    Returns
    -------
    str
        The README with the block replaced.

    Raises
    ------
    ValueError
        If the markers are missing or out of order.

    """
    table = compact_table() if table is None else table
    begin = text.find(README_BEGIN)
    end = text.find(README_END)
    if begin < 0 or end < begin:
        raise ValueError(f'README needs the lines {README_BEGIN} and {README_END}')
    head = text[:begin + len(README_BEGIN)]
    return head + '\n' + table + text[end:]


def readme_block(text: str) -> str:
    """
    Return the text between the README's marker lines (without the markers).

    Parameters
    ----------
    text : str
        README content.

    Returns
    -------
    str
        The block, starting after the begin marker's newline.

    Raises
    ------
    ValueError
        If the markers are missing or out of order.

    """
    begin = text.find(README_BEGIN)
    end = text.find(README_END)
    if begin < 0 or end < begin:
        raise ValueError(f'README needs the lines {README_BEGIN} and {README_END}')
    return text[begin + len(README_BEGIN):end].lstrip('\n')


def main(argv: Optional[Sequence[str]] = None) -> int:
    """
    Print or update the files generated from the schema.

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments (``--yaml``, ``--markdown`` or ``--update DIR``).

    Returns
    -------
    int
        Exit code.

    """
    parser = argparse.ArgumentParser(
        prog='python -m apf_dwa_planner.tools.paramdoc',
        description='Generate config/planner.yaml and the README parameter table from the '
                    'parameter schema.')
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument('--yaml', action='store_true', help='print config/planner.yaml')
    group.add_argument('--markdown', action='store_true', help='print the README table')
    group.add_argument('--update', metavar='DIR',
                       help='rewrite DIR/config/planner.yaml, DIR/doc/parameters.md and the '
                            'block in DIR/README.md')
    args = parser.parse_args(argv)
    if args.yaml:
        sys.stdout.write(yaml_text())
    elif args.markdown:
        sys.stdout.write(markdown_table())
    else:
        config_path = os.path.join(args.update, 'config', 'planner.yaml')
        with open(config_path, 'w', encoding='utf-8') as stream:
            stream.write(yaml_text())
        readme_path = os.path.join(args.update, 'README.md')
        with open(readme_path, encoding='utf-8') as stream:
            text = stream.read()
        with open(readme_path, 'w', encoding='utf-8') as stream:
            stream.write(replace_readme_block(text))
        page_path = os.path.join(args.update, PARAMETERS_PAGE)
        os.makedirs(os.path.dirname(page_path), exist_ok=True)
        with open(page_path, 'w', encoding='utf-8') as stream:
            stream.write(parameters_page())
        print(f'wrote {config_path}, {page_path} and the parameter table in {readme_path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
