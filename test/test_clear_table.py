"""run_trials --clear-table: a scene of several objects through the three node processes,
picked until the table is clear (a cluster with a push that makes room first); arguments
that do not fit are refused."""
import json
import os
import pathlib
import subprocess

import pytest

from grasp_vision.config import config_path
from grasp_vision.textfiles import load_yaml
from sim_bridge import trials

ROOT = pathlib.Path(__file__).resolve().parents[1]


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


def test_a_cluster_gets_a_push_and_then_every_object_is_picked(tmp_path):
    # Three dev objects 1.1-2.1 cm from each other (test_push.py): no grasp is reachable, so
    # the planner's first goal pushes one of them clear and ends with strategy push.
    with open(ROOT / 'test' / 'data' / 'cluster_dev_scene.json', encoding='utf-8') as stream:
        documents = json.load(stream)['objects']
    runner = trials.Trials(load_yaml(config_path('trials.yaml')),
                           int(os.environ['ROS_DOMAIN_ID']), str(tmp_path), 0)
    try:
        line = runner.clear('cluster', documents, str(tmp_path))
    finally:
        runner.close()
    first = line['picks'][0]
    assert first['error'].startswith('push: object ') and not first['success'], line
    assert first['phase_reached'] == 'retreat' and first['pushed_m'] > 0.03, line
    assert line['pushes'] == 1 and line['disturbed'] == 0, line
    assert line['cleared'] == 3 and line['stop'] == 'cleared', line
    assert line['attempts'] <= 5, line


@pytest.mark.parametrize('arguments', [
    ['--objects', config_path('objects', 'box_8x6.json'), '--clear-table', '2'],
    ['--objects', config_path('objects', 'prism_40.json'), '--clear-table', '1']])
def test_clear_table_refuses_more_objects_than_given_and_standing_ones(arguments):
    done = subprocess.run([trials.executable('run_trials'), *arguments], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2 and '--clear-table' in done.stderr
