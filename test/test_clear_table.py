"""run_trials --clear-table: a scene of several objects through the three node processes,
picked until the table is clear; arguments that do not fit are refused."""
import json
import subprocess

import pytest

from grasp_vision.config import config_path
from sim_bridge import trials


def test_a_table_of_two_objects_is_cleared_one_pick_each(tmp_path):
    specs = [config_path('objects', name) for name in ('box_8x6.json', 'disk_5.json')]
    done = subprocess.run([trials.executable('run_trials'), '--json', '--seed', '3',
                           '--objects', *specs, '--clear-table', '2', '--scenes', '1',
                           '--log-dir', str(tmp_path), '--out', str(tmp_path / 'out')],
                          capture_output=True, text=True, timeout=400)
    lines = [json.loads(line) for line in done.stdout.splitlines() if line.startswith('{')]
    assert done.returncode == 0, done.stdout + done.stderr
    scene, summary = lines
    assert len(scene['objects']) == 2
    assert scene['cleared'] == 2 and scene['stop'] == 'cleared', scene
    assert [p['success'] for p in scene['picks']] == [True, True]
    assert sorted(p['object'] for p in scene['picks']) == sorted(scene['objects'])
    assert all(p['lift_height_m'] >= trials.MIN_LIFT_M for p in scene['picks'])
    assert summary['cleared'] == summary['objects'] == 2
    assert summary['attempts_per_object'] == 1.0
    written = (tmp_path / 'out' / 'scenes.jsonl').read_text().splitlines()
    assert [json.loads(line) for line in written] == lines


@pytest.mark.parametrize('arguments', [
    ['--objects', config_path('objects', 'box_8x6.json'), '--clear-table', '2'],
    ['--objects', config_path('objects', 'prism_40.json'), '--clear-table', '1']])
def test_clear_table_refuses_more_objects_than_given_and_standing_ones(arguments):
    done = subprocess.run([trials.executable('run_trials'), *arguments], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2 and '--clear-table' in done.stderr
