"""detect_image: interface, JSON lines, errors (SPEC 5)."""
import json
import subprocess
import sys

import numpy as np
import pytest

from grasp_vision import cli, synthetic
from grasp_vision.camera import PinholeCamera, write_camera_yaml

LIBRARY = synthetic.shape_library()


@pytest.fixture()
def scene_files(tmp_path):
    shape = LIBRARY['ring'].moved(np.array([320.0, 240.0]))
    paths = []
    for index, look in enumerate([synthetic.Appearance(), synthetic.Appearance(
            table_rgb=(210, 200, 190), object_rgb=(40, 60, 80))]):
        path = tmp_path / f'scene{index}.png'
        cli.write_rgb(str(path), synthetic.render([shape], look=look, seed=index))
        paths.append(str(path))
    camera = tmp_path / 'camera.yaml'
    write_camera_yaml(str(camera), PinholeCamera.default_for(640, 480), 640, 480)
    params = tmp_path / 'params.yaml'
    params.write_text('/**:\n  ros__parameters:\n    friction_coefficient: 0.4\n'
                      '    finger_width_m: 0.02\n    position_tolerance_m: 0.004\n'
                      '    curvature_threshold: 25.0\n    object_plane_depth_m: 0.5\n')
    return paths, str(camera), str(params)


def test_json_lines_in_input_order(scene_files, capsys):
    paths, camera, params = scene_files
    status = cli.main(['--json', '--camera-info', camera, '--params-file', params] + paths)
    lines = capsys.readouterr().out.strip().splitlines()
    assert status == 0 and len(lines) == 2
    documents = [json.loads(line) for line in lines]
    assert [d['image'] for d in documents] == paths
    for document in documents:
        assert document['schema'] == 'grasp_vision/candidates/1'
        assert document['grasps'] and document['timing_ms']['total'] > 0
        assert {g['kind'] for g in document['grasps']} >= {'expand'}


def test_unreadable_image_gives_an_error_line_and_status_1(scene_files, tmp_path, capsys):
    paths, camera, _ = scene_files
    broken = tmp_path / 'broken.png'
    broken.write_bytes(b'not a png')
    status = cli.main(['--json', '--camera-info', camera, str(broken), paths[0]])
    lines = [json.loads(line) for line in capsys.readouterr().out.strip().splitlines()]
    assert status == 1 and 'error' in lines[0] and lines[1]['grasps']


def test_camera_size_mismatch_is_reported(scene_files, tmp_path, capsys):
    paths, _, _ = scene_files
    camera = tmp_path / 'small.yaml'
    write_camera_yaml(str(camera), PinholeCamera.default_for(320, 240), 320, 240)
    assert cli.main(['--json', '--camera-info', str(camera), paths[0]]) == 1
    assert '320x240' in json.loads(capsys.readouterr().out)['error']


def test_bad_params_file_is_a_usage_error(scene_files, tmp_path, capsys):
    paths, _, _ = scene_files
    params = tmp_path / 'bad.yaml'
    params.write_text('/**:\n  ros__parameters:\n    friction_coefficient: -1.0\n')
    assert cli.main(['--params-file', str(params), paths[0]]) == 2
    assert 'friction_coefficient' in capsys.readouterr().err


def test_text_summary_and_debug_images(scene_files, tmp_path, capsys):
    paths, camera, _ = scene_files
    debug = tmp_path / 'debug'
    assert cli.main(['--camera-info', camera, '--debug-dir', str(debug), paths[0]]) == 0
    assert 'grasps' in capsys.readouterr().out
    assert (debug / 'scene0_annotated.png').exists()


def test_demo_writes_its_outputs(tmp_path):
    assert cli.main(['--demo', '--out', str(tmp_path)]) == 0
    for name in ('demo_scene.png', 'demo_annotated.png', 'demo_candidates.json',
                 'demo_camera.yaml'):
        assert (tmp_path / name).exists()


def test_module_runs_as_a_program(scene_files):
    paths, camera, _ = scene_files
    done = subprocess.run([sys.executable, '-m', 'grasp_vision.cli', '--json',
                           '--camera-info', camera, paths[1]],
                          capture_output=True, text=True, timeout=120, check=True)
    assert json.loads(done.stdout)['image'] == paths[1]
