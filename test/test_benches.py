"""The detector's benchmarks run end to end on a few frames and say what they measured."""
import json
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]


def run(script, *arguments, cwd):
    done = subprocess.run([sys.executable, str(ROOT / 'bench' / script), *arguments],
                          capture_output=True, text=True, cwd=cwd, timeout=300, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def test_detector_bench_times_this_checkout_beside_another(tmp_path):
    """The same tree as the 'earlier' checkout: its documents must all agree."""
    output = run('detector_bench.py', '--scenes', '2', '--crowded', '1', '--repeats', '1',
                 '--baseline', '1', '--before', str(ROOT), cwd=tmp_path)
    summary = json.loads((tmp_path / 'out' / 'detector_bench.json').read_text())
    (earlier,) = [v for k, v in summary['versions'].items() if k != 'this checkout']
    assert earlier['same_documents'] == 2 + 2  # two scenes, the coins and one render
    assert summary['versions']['this checkout']['median_ms'] > 0
    assert 'same documents on 4/4 frames' in output and summary['baseline']['speedup_median'] > 1
    settings = "each version's node's process settings"
    assert summary['process'] == settings and settings in output


def test_photo_quality_judges_the_photograph_and_renders(tmp_path):
    output = run('photo_quality.py', '--renders', '1', '--mesh-cells', '12', cwd=tmp_path)
    lines = [line for line in output.splitlines() if 'grasps' in line]
    assert len(lines) == 2 and 'real photograph (coins)' in lines[0]
    assert 'objects with a valid grasp' in lines[1] and '/ 24' in lines[0]


def test_sim_stereo_bench_measures_tables_and_tops_on_pybullet_renders(tmp_path):
    output = run('sim_stereo_bench.py', '--split', 'dev', '--per-family', '1',
                 '--thin-per-family', '0', cwd=tmp_path)
    report = json.loads((tmp_path / 'out' / 'sim_stereo_bench.json').read_text())['report']
    assert set(report) == {'8-60 mm'}
    every = report['8-60 mm']['all']
    assert every['objects'] == len(report['8-60 mm']['families']) == 11
    assert every['table_within_2mm'] >= 10 and every['top_within_2mm'] >= 10
    assert 'objects 8-60 mm thick (dev):' in output and 'superellipse: table within' in output


def test_stereo_bench_measures_tables_and_thicknesses(tmp_path):
    output = run('stereo_bench.py', '--pairs', '2', '--thin', '1', '--repeats', '1',
                 cwd=tmp_path)
    report = json.loads((tmp_path / 'out' / 'stereo_bench.json').read_text())['report']
    assert set(report) == {'8-60 mm', '5-8 mm'} and report['8-60 mm']['pairs'] == 2
    assert report['8-60 mm']['time_ms_median'] > 0
    assert all(row['thickness_within_2mm'] == 1.0 for row in report.values())
    assert 'thickness within 2 mm 100%' in output


def test_standing_bench_finds_boxes_only_their_height_shows(tmp_path):
    """With this tree as the 'earlier' checkout too: its worker scores the same."""
    output = run('standing_bench.py', '--pairs', '2', '--thin', '0', '--crowded', '0',
                 '--repeats', '1', '--seed', '5', '--before', str(ROOT), cwd=tmp_path)
    report = json.loads((tmp_path / 'out' / 'standing_bench.json').read_text())['report']
    assert set(report) == {'8-60 mm'}
    rows = report['8-60 mm']
    by_height, by_colour = rows['height and colour'], rows['colour alone']
    assert by_height['boxes'] >= 2 and by_height['found'] == by_height['boxes']
    assert by_colour['found'] < by_height['found'] and by_height['stereo_ms_median'] > 0
    assert by_height['segmentation_ms_median'] > 0
    (earlier,) = [row for mode, row in rows.items() if mode.startswith('before (')]
    assert {key: earlier[key] for key in ('found', 'grasped', 'contacts')} == {
        key: by_height[key] for key in ('found', 'grasped', 'contacts')}
    assert '8-60 mm, height and colour:' in output and 'boxes found' in output
