"""The ament layout: the README's colcon line builds both packages (the interface package
nested in the repository and the root package), ``ros2 run`` finds the executables, and the
closed loop runs from the install: three node processes started from ``lib/grasp_vision``
with the YAML files of ``share/grasp_vision/config`` and the camera topic remapped by
``--ros-args -r``, talking over the install's typed messages and action; and the installed
``grasp_tool`` against those nodes: typed candidates, a goal cancelled at its first feedback,
a simulator reset and the next goal's feedback and success."""
import json
import os
import pathlib
import shutil
import signal
import subprocess
import sys
import threading
import time

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGE_FILES = ['package.xml', 'setup.py', 'setup.cfg', 'resource', 'config', 'urdf',
                 'grasp_vision', 'grasp_executor', 'sim_bridge', 'grasp_vision_interfaces']


def readme_colcon_line() -> list[str]:
    """The README's one ``colcon build`` line, as arguments."""
    text = (ROOT / 'README.md').read_text(encoding='utf-8')
    (line,) = [line.strip() for line in text.splitlines()
               if line.strip().startswith('cd ~/ws && colcon build')]
    return line.split('&&', 1)[1].split()


@pytest.fixture(scope='module')
def built(tmp_path_factory):
    """(workspace, install prefix, environment of a sourced workspace)."""
    tmp_path = tmp_path_factory.mktemp('colcon')
    source = tmp_path / 'src' / 'grasp_vision'
    source.mkdir(parents=True)
    for name in PACKAGE_FILES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, source / name, ignore=shutil.ignore_patterns('__pycache__'))
        else:
            shutil.copy(path, source / name)
    command = readme_colcon_line()
    assert command[:2] == ['colcon', 'build']
    command[0] = str(pathlib.Path(sys.executable).with_name('colcon'))
    venv = pathlib.Path(sys.prefix)
    environment = dict(os.environ, COLCON_LOG_PATH=str(tmp_path / 'log'),
                       AMENT_PREFIX_PATH=str(venv),  # what sourcing ROS 2 (here: the venv) sets
                       PATH=f"{venv / 'bin'}{os.pathsep}{os.environ.get('PATH', '')}")
    done = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=900,
                          env=environment)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    install = tmp_path / 'install' / 'grasp_vision'
    interfaces = tmp_path / 'install' / 'grasp_vision_interfaces'
    sites = [next(prefix.glob('lib/python3*/site-packages')) for prefix in (install, interfaces)]
    # what sourcing install/setup.bash does
    sourced = dict(os.environ, PYTHONPATH=os.pathsep.join(map(str, sites)),
                   AMENT_PREFIX_PATH=os.pathsep.join(map(str, (install, interfaces, venv))),
                   LD_LIBRARY_PATH=os.pathsep.join(filter(None, (
                       str(interfaces / 'lib'), os.environ.get('LD_LIBRARY_PATH', '')))))
    return tmp_path, install, sourced


def test_colcon_build_gives_the_ros2_run_layout(built):
    tmp_path, install, sourced = built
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
    assert len(list((share / 'grasp_vision' / 'config' / 'objects').glob('*.json'))) >= 24
    probe = 'import grasp_vision; print(grasp_vision.__file__)'
    where = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                           timeout=120, check=True, env=sourced, cwd=tmp_path)
    assert where.stdout.startswith(str(site))
    interfaces = tmp_path / 'install' / 'grasp_vision_interfaces'
    probe = ('from grasp_vision_interfaces.action import ExecuteGrasp; '
             'import grasp_vision_interfaces; print(grasp_vision_interfaces.__file__)')
    where = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                           timeout=120, check=True, env=sourced, cwd=tmp_path)
    assert where.stdout.startswith(str(interfaces)), where.stdout
    done = subprocess.run([str(executable), '--help'], capture_output=True, text=True,
                          timeout=120, check=True, env=sourced, cwd=tmp_path)
    assert 'friction_coefficient' in done.stdout and 'grasp_candidates' in done.stdout
    planner = subprocess.run([str(install / 'lib' / 'grasp_vision' / 'planner'), '--help'],
                             capture_output=True, text=True, timeout=120, check=True,
                             env=sourced, cwd=tmp_path)
    assert '~/execute_grasp' in planner.stdout


def test_a_closed_loop_trial_runs_from_the_install(built):
    tmp_path, install, sourced = built
    config = install / 'share' / 'grasp_vision' / 'config'
    out, logs = tmp_path / 'out', tmp_path / 'logs'
    done = subprocess.run([str(install / 'lib' / 'grasp_vision' / 'run_trials'), '--json',
                           '--objects', str(config / 'objects' / 'box_11x7.json'),
                           '--out', str(out), '--log-dir', str(logs)],
                          capture_output=True, text=True, timeout=400, env=sourced, cwd=tmp_path)
    lines = [json.loads(line) for line in done.stdout.splitlines() if line.startswith('{')]
    assert done.returncode == 0, done.stdout + done.stderr
    trial, summary = lines
    assert trial['success'], trial
    assert trial['strategy'] == 'direct' and trial['lift_height_m'] >= 0.08
    assert trial['slip_m'] < 0.01
    assert summary['success_rate'] == 1.0
    # the nodes were the installed executables, with the installed YAML files and remaps
    detector = (logs / 'detector.log').read_text().splitlines()[0]
    assert detector.startswith(str(install / 'lib' / 'grasp_vision' / 'detector'))
    assert f'--params-file {config / "detector.yaml"}' in detector
    assert '-r image:=camera/image_raw' in detector
    # the executed triplet is one the detector published for the frame the plan used
    executed = json.loads((out / 'box_11x7_candidates.json').read_text())
    stamp = executed['document']['stamp']
    assert executed['executed']['candidates_stamp'] == f"{stamp['sec']}.{stamp['nanosec']:09d}"
    rank = int(executed['executed']['rank'])
    assert executed['document']['grasps'][rank]['rank'] == rank
    assert (out / 'box_11x7_frame.png').stat().st_size > 0
    assert (out / 'box_11x7_phases.png').stat().st_size > 0


class InstalledGraph:
    """The three nodes started from the install, with its YAML files, on this test's
    domain; :meth:`tool` runs the installed ``grasp_tool`` and gives its lines, each with the
    wall time it was printed at."""

    def __init__(self, install: pathlib.Path, environment: dict, logs: pathlib.Path) -> None:
        from sim_bridge.trials import NODES, REMAPS
        self.install, self.environment = install, environment
        config = install / 'share' / 'grasp_vision' / 'config'
        logs.mkdir(exist_ok=True)
        self.processes = []
        for name in NODES:
            command = [str(install / 'lib' / 'grasp_vision' / name), '--ros-args',
                       '--params-file', str(config / f'{name}.yaml'), *REMAPS.get(name, [])]
            with open(logs / f'{name}.log', 'w', encoding='utf-8') as log:
                self.processes.append(subprocess.Popen(command, env=environment, stdout=log,
                                                       stderr=subprocess.STDOUT))

    def tool(self, *arguments: str, timeout: float = 240.0) -> tuple[int, list]:
        """(exit status, [(seconds since the start, line), ...]) of one grasp_tool run."""
        started = time.monotonic()
        process = subprocess.Popen([str(self.install / 'lib' / 'grasp_vision' / 'grasp_tool'),
                                    *arguments], env=self.environment, text=True,
                                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        lines = []
        deadline = threading.Timer(timeout, process.kill)
        deadline.start()
        try:
            for line in process.stdout:
                lines.append((time.monotonic() - started, line.rstrip()))
            return process.wait(), lines
        finally:
            deadline.cancel()

    def close(self) -> None:
        for process in self.processes:
            process.send_signal(signal.SIGINT)
        for process in self.processes:
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def test_the_installed_nodes_serve_typed_candidates_goals_feedback_cancel_and_reset(built):
    tmp_path, install, sourced = built
    graph = InstalledGraph(install, sourced, tmp_path / 'graph_logs')
    try:
        code, lines = graph.tool('echo', '--count', '2', timeout=120.0)
        assert code == 0, lines
        assert sum('grasps' in text for _, text in lines) == 2, lines  # typed, consistent
        # cancelled at its first feedback: CANCELED within 10 s, the hand opened
        code, lines = graph.tool('goal', '--cancel-after', '0')
        first = next(t for t, text in lines if text.startswith('feedback:'))
        done, result = next((t, text) for t, text in lines if text.startswith('result:'))
        assert code == 1 and result.startswith('result: CANCELED success=False'), lines
        assert done - first < 10.0, lines
        code, lines = graph.tool('reset')
        assert code == 0 and lines[-1][1].startswith('success=True'), lines
        code, lines = graph.tool('echo', '--count', '3', timeout=120.0)  # the new scene's
        assert code == 0, lines
        code, lines = graph.tool('goal')
        phases = {text.split(':')[1].strip() for _, text in lines
                  if text.startswith('feedback:')}
        assert code == 0 and lines[-1][1].startswith('result: SUCCEEDED success=True'), lines
        assert len(phases) >= 3, lines
    finally:
        graph.close()
