"""The cores stay ROS-free: importing them in a fresh interpreter never loads rclpy (and the
sim_bridge cores load PyBullet only when a world is created)."""
import subprocess
import sys

import pytest

CORES = ['grasp_vision.detector', 'grasp_vision.cli', 'grasp_vision.drawing',
         'grasp_vision.groundtruth', 'grasp_executor.hands', 'grasp_executor.outline',
         'grasp_executor.configuration', 'grasp_executor.direct', 'grasp_executor.executor',
         'grasp_executor.baselines', 'sim_bridge.objects', 'sim_bridge.plan_capture',
         'sim_bridge.bodies', 'sim_bridge.world', 'sim_bridge.library']


@pytest.mark.parametrize('module', CORES)
def test_core_imports_without_rclpy(module):
    code = (f'import sys, importlib; importlib.import_module({module!r}); '
            "bad = [m for m in sys.modules if m.startswith(('rclpy', 'rcl_interfaces', "
            "'pybullet'))]; "
            'print(bad); sys.exit(1 if bad else 0)')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
