"""The README is a user's guide that tells the truth: short, and naming every parameter each
node declares and every option of each command-line tool."""
import pathlib
import re

import pytest

from grasp_executor.grasp_tool import build_parser as grasp_tool_parser
from grasp_vision.cli import build_parser as detect_image_parser
from grasp_vision.config import PARAMETERS
from sim_bridge.plan_capture import build_parser as plan_capture_parser
from sim_bridge.trials import build_parser as run_trials_parser

ROOT = pathlib.Path(__file__).resolve().parents[1]
README = (ROOT / 'README.md').read_text(encoding='utf-8')
MAX_CHARS = 16_000


def declared(source: str) -> list[str]:
    """Parameter names a node declares through its CheckedParameters table."""
    text = (ROOT / source).read_text(encoding='utf-8')
    return re.findall(r"table\.(?:number|declare)\(\s*'([a-z_]+)'", text)


def test_readme_is_a_guide_not_a_notebook():
    size = len(README.encode('utf-8'))  # bytes, as `wc -c` counts them: at most as many
    assert size <= MAX_CHARS, f'README.md has {size} bytes'  # characters


@pytest.mark.parametrize('name', [spec.name for spec in PARAMETERS]
                         + declared('grasp_executor/node.py') + declared('sim_bridge/node.py'))
def test_every_parameter_is_in_the_readme(name):
    assert f'`{name}`' in README


def test_the_parameter_reader_finds_the_nodes_tables():
    assert {'friction_coefficient', 'grasp_source', 'camera_pose'} <= set(
        declared('grasp_executor/node.py'))
    assert {'object', 'real_time_factor', 'stereo_baseline_m'} <= set(
        declared('sim_bridge/node.py'))


def long_options(parser) -> list[str]:
    """Every ``--option`` of a parser and of its subcommands."""
    found = []
    for action in parser._actions:
        found += [o for o in action.option_strings if o.startswith('--') and o != '--help']
        if isinstance(action.choices, dict):  # subcommands
            for sub in action.choices.values():
                found += long_options(sub)
    return found


@pytest.mark.parametrize('parser', [detect_image_parser, plan_capture_parser,
                                    run_trials_parser, grasp_tool_parser])
def test_every_command_line_option_is_in_the_readme(parser):
    usage = parser()
    options = long_options(usage)
    assert options
    missing = [option for option in options if option not in README]
    assert not missing, f'{usage.prog}: {missing}'
