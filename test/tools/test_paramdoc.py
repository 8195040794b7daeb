"""
The generated files stay in step with the parameter schema (``apf_dwa_planner.tools.paramdoc``).

``config/planner.yaml`` == generated text, the README block == generated table, and the
generator's command line. Moved from ``test/test_parameters.py`` with the generator; the
schema is the ROS layer's (:data:`apf_dwa_planner.ros.parameters.ALL_PARAMETERS`), so this
module imports rclpy's message packages (it starts no node and no process).
"""

from pathlib import Path

from apf_dwa_planner.ros.parameters import ALL_PARAMETERS
from apf_dwa_planner.ros.parameters import NODE_NAME
from apf_dwa_planner.tools.paramdoc import compact_table
from apf_dwa_planner.tools.paramdoc import main
from apf_dwa_planner.tools.paramdoc import markdown_table
from apf_dwa_planner.tools.paramdoc import PARAMETERS_PAGE
from apf_dwa_planner.tools.paramdoc import parameters_page
from apf_dwa_planner.tools.paramdoc import readme_block
from apf_dwa_planner.tools.paramdoc import replace_readme_block
from apf_dwa_planner.tools.paramdoc import yaml_text
import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.ros  # the schema comes from the ROS layer (imports rclpy's messages)


def test_config_file_equals_generated_text():
    path = REPO / 'config' / 'planner.yaml'
    assert path.read_text(encoding='utf-8') == yaml_text(), (
        'config/planner.yaml is stale: run python -m apf_dwa_planner.tools.paramdoc --update .')


def test_generated_yaml_holds_every_default_with_a_comment():
    text = yaml_text()
    data = yaml.safe_load(text)
    params = data[NODE_NAME]['ros__parameters']
    assert list(params) == [s.name for s in ALL_PARAMETERS]
    for spec in ALL_PARAMETERS:
        value = params[spec.name]
        if spec.kind == 'double_array':
            assert tuple(value) == tuple(spec.default)
            assert all(isinstance(v, float) for v in value)
        else:
            assert value == spec.default and type(value) is type(spec.default), spec.name
    lines = text.splitlines()
    for spec in ALL_PARAMETERS:
        index = next(i for i, line in enumerate(lines)
                     if line.startswith(f'    {spec.name}:'))
        assert lines[index - 1].startswith('    # '), spec.name


def test_readme_block_equals_generated_table():
    text = (REPO / 'README.md').read_text(encoding='utf-8')
    assert readme_block(text) == compact_table(), (
        'the README parameter table is stale: run python -m apf_dwa_planner.tools.paramdoc '
        '--update .')


def test_parameters_page_equals_generated_text():
    text = (REPO / PARAMETERS_PAGE).read_text(encoding='utf-8')
    assert text == parameters_page(), (
        'doc/parameters.md is stale: run python -m apf_dwa_planner.tools.paramdoc --update .')
    assert markdown_table() in text


def test_compact_table_has_one_row_per_parameter():
    lines = compact_table().splitlines()
    assert len(lines) == 2 + len(ALL_PARAMETERS)
    for spec, line in zip(ALL_PARAMETERS, lines[2:]):
        assert line.startswith(f'| `{spec.name}` | {spec.kind} |')


def test_markdown_table_has_one_row_per_parameter():
    lines = markdown_table().splitlines()
    assert len(lines) == 2 + len(ALL_PARAMETERS)
    for spec, line in zip(ALL_PARAMETERS, lines[2:]):
        assert line.startswith(f'| `{spec.name}` | {spec.kind} |')
        assert line.count(' | ') == 5


def test_replace_readme_block_round_trip():
    text = '# T\n\nintro\n<!-- parameters:begin -->\nold\n<!-- parameters:end -->\nrest\n'
    new = replace_readme_block(text)
    assert new.startswith('# T\n\nintro\n<!-- parameters:begin -->\n')
    assert new.endswith('<!-- parameters:end -->\nrest\n')
    assert readme_block(new) == compact_table()
    with pytest.raises(ValueError):
        replace_readme_block('# no markers\n')


def test_main_prints_yaml_and_markdown(capsys):
    assert main(['--yaml']) == 0
    assert capsys.readouterr().out == yaml_text()
    assert main(['--markdown']) == 0
    assert capsys.readouterr().out == markdown_table()


def test_main_update_rewrites_the_three_files(tmp_path):
    (tmp_path / 'config').mkdir()
    (tmp_path / 'README.md').write_text(
        '# x\n<!-- parameters:begin -->\n<!-- parameters:end -->\n', encoding='utf-8')
    assert main(['--update', str(tmp_path)]) == 0
    assert (tmp_path / 'config' / 'planner.yaml').read_text(encoding='utf-8') == yaml_text()
    assert readme_block((tmp_path / 'README.md').read_text(encoding='utf-8')) \
        == compact_table()
    assert (tmp_path / PARAMETERS_PAGE).read_text(encoding='utf-8') == parameters_page()
