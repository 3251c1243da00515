"""The ament layout: colcon builds the package and ``ros2 run`` finds its executables."""
import os
import pathlib
import shutil
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGE_FILES = ['package.xml', 'setup.py', 'setup.cfg', 'resource', 'config', 'urdf',
                 'grasp_vision', 'grasp_executor', 'sim_bridge']


def test_colcon_build_gives_the_ros2_run_layout(tmp_path):
    source = tmp_path / 'src' / 'grasp_vision'
    source.mkdir(parents=True)
    for name in PACKAGE_FILES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, source / name, ignore=shutil.ignore_patterns('__pycache__'))
        else:
            shutil.copy(path, source / name)
    colcon = pathlib.Path(sys.executable).with_name('colcon')
    environment = dict(os.environ, COLCON_LOG_PATH=str(tmp_path / 'log'))
    subprocess.run([str(colcon), 'build', '--base-paths', 'src'], cwd=tmp_path, check=True,
                   capture_output=True, text=True, timeout=600, env=environment)
    install = tmp_path / 'install' / 'grasp_vision'
    executable = install / 'lib' / 'grasp_vision' / 'detector'
    assert executable.exists() and os.access(executable, os.X_OK)
    assert (install / 'lib' / 'grasp_vision' / 'detect_image').exists()
    share = install / 'share'
    assert (share / 'grasp_vision' / 'package.xml').exists()
    assert (share / 'grasp_vision' / 'config' / 'detector.yaml').exists()
    assert (share / 'grasp_vision' / 'urdf' / 'barrett_bh8_282.urdf').exists()
    for name in ('sim_bridge', 'planner', 'plan_capture'):
        assert (install / 'lib' / 'grasp_vision' / name).exists()
    assert (share / 'grasp_vision' / 'config' / 'finger_units.yaml').exists()
    assert (share / 'ament_index' / 'resource_index' / 'packages' / 'grasp_vision').exists()
    (site,) = install.glob('lib/python3*/site-packages')
    sourced = dict(os.environ, PYTHONPATH=str(site))  # what sourcing install/setup.bash does
    probe = 'import grasp_vision; print(grasp_vision.__file__)'
    where = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                           timeout=120, check=True, env=sourced, cwd=tmp_path)
    assert where.stdout.startswith(str(site))
    done = subprocess.run([str(executable), '--help'], capture_output=True, text=True,
                          timeout=120, check=True, env=sourced, cwd=tmp_path)
    assert 'friction_coefficient' in done.stdout and 'grasp_candidates' in done.stdout
    planner = subprocess.run([str(install / 'lib' / 'grasp_vision' / 'planner'), '--help'],
                             capture_output=True, text=True, timeout=120, check=True,
                             env=sourced, cwd=tmp_path)
    assert '~/execute' in planner.stdout
