"""Soak: the detector at the camera rate, then consecutive closed-loop trials (issue 6).

    .venv/bin/python bench/soak.py [--frames 10000] [--rate 10] [--trials 200] [--seed 5]

Part 1, the detector as its own process (``node_command('detector')`` with the overhead
scene's settings of ``config/trials.yaml``). 24 overhead frames of random lying objects are
rendered once by the simulator's camera and published in turn at ``--rate`` Hz, each stamped
as it is sent, as a camera driver does. Printed: frames sent, processed (answered) and
dropped; latency (an answer's arrival minus its image's stamp) median, p95 and max, and the
core's own share (``timing_ms.total``); the
detector's resident memory after :data:`WARM_UP_FRAMES` frames and at the end; whether it
died.

Part 2, ``--trials`` consecutive trials of ``run_trials`` (its three node processes, its
judge: reset, detect, plan, execute, lift, hold, shake) without restarting the nodes: random
lying objects (:func:`sim_bridge.library.random_lying`), every tenth one an upright prism
of ``config/objects/``. Printed: trials run, successes, failures by phase reached, each
node's resident memory after the first trial, after :data:`WARM_UP_TRIALS` trials, every
:data:`MEMORY_EVERY` trials and at the end, its growth from the warm-up and from the first
trial to the end, the part of it in shared memory (pages of the Fast DDS segments touched so
far, bounded by their size), any node that died.

ROS traffic stays on this machine (:func:`sim_bridge.trials.environment`, a domain of its
own). Nothing here runs in ``make test``.
"""
from __future__ import annotations

import argparse
import collections
import glob
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))

import numpy as np  # noqa: E402
import yaml  # noqa: E402

from grasp_vision.config import config_path  # noqa: E402
from sim_bridge import library, trials, world  # noqa: E402
from sim_bridge.objects import load_spec, spec_from_document  # noqa: E402

FRAME_COUNT = 24
WARM_UP_FRAMES = 500
PRISM_EVERY = 10
MEMORY_EVERY = 20  # trials between samples of the nodes' resident memory
WARM_UP_TRIALS = 10  # one round of the trial mix; 5 % of 200, as WARM_UP_FRAMES is of 10 000


def stray_nodes() -> list[str]:
    """Node processes of this package already running (a crashed run's leftovers perturb
    the latency and the trials): 'pid command' lines."""
    found = []
    for status in glob.glob('/proc/[0-9]*/cmdline'):
        try:
            with open(status, 'rb') as stream:
                command = stream.read().replace(b'\0', b' ').decode(errors='replace').strip()
        except OSError:
            continue
        if any(f'grasp_vision/{name} ' in command + ' ' for name in trials.NODES):
            found.append(f'{status.split("/")[2]} {command[:100]}')
    return found


def render_frames(seed: int):
    """Overhead images (rgb8 messages) of random lying objects and the camera's K."""
    from std_msgs.msg import Header

    from grasp_vision.conversions import rgb_to_image
    sim = world.SimWorld()
    camera = world.overhead_camera()
    rng = np.random.default_rng(seed)
    frames = []
    for index in range(FRAME_COUNT):
        sim.reset()
        sim.add_object(spec_from_document(library.random_lying(rng, index)))
        rgb, _ = sim.render(camera)
        frames.append(rgb_to_image(rgb, Header(frame_id='camera_optical_frame')))
    sim.close()
    return frames, camera


def detector_soak(frames: int, rate_hz: float, seed: int, log_dir: str) -> dict:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import CameraInfo, Image

    from grasp_vision.node import IMAGE_QOS, LATCHED
    from grasp_vision_interfaces.msg import GraspCandidates

    images, camera = render_frames(seed)
    with open(config_path('trials.yaml'), encoding='utf-8') as stream:
        settings = yaml.safe_load(stream)['overhead']['detector']
    log = open(os.path.join(log_dir, 'detector.log'), 'w', encoding='utf-8')  # noqa: SIM115
    process = subprocess.Popen(trials.node_command('detector', settings), stdout=log,
                               stderr=subprocess.STDOUT, env=os.environ.copy())
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('soak_camera', context=context)
    image_pub = node.create_publisher(Image, 'camera/image_raw', IMAGE_QOS)
    info_pub = node.create_publisher(CameraInfo, 'camera/camera_info', qos_profile_sensor_data)
    info = CameraInfo(width=camera.width, height=camera.height,
                      k=[float(v) for v in camera.k.ravel()])
    info.header.frame_id = 'camera_optical_frame'
    latencies: list[float] = []
    core_ms: list[float] = []

    def on_candidates(message):
        arrived = node.get_clock().now().nanoseconds * 1e-9  # before parsing the document
        sent = message.header.stamp.sec + 1e-9 * message.header.stamp.nanosec
        latencies.append(arrived - sent)
        core_ms.append(message.processing_ms)

    node.create_subscription(GraspCandidates, 'grasp_candidates', on_candidates, LATCHED)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    result = {'frames_sent': 0, 'memory_kb': {}, 'died': False}
    try:
        deadline = time.monotonic() + 60.0
        while image_pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.05)
        next_time = time.monotonic()
        for index in range(frames):
            now = node.get_clock().now().to_msg()
            info.header.stamp = now
            info_pub.publish(info)
            message = images[index % len(images)]
            message.header.stamp = now
            image_pub.publish(message)
            result['frames_sent'] += 1
            if index == WARM_UP_FRAMES:
                result['memory_kb']['warm'] = trials.memory_kb(process.pid)['VmRSS']
            if process.poll() is not None:
                result['died'] = True
                break
            if index % 1000 == 0:
                trials.progress(index, frames, 'detector soak')
            next_time += 1.0 / rate_hz
            time.sleep(max(0.0, next_time - time.monotonic()))
        time.sleep(1.0)
        if process.poll() is None:
            result['memory_kb']['end'] = trials.memory_kb(process.pid)['VmRSS']
        else:
            result['died'] = True
    finally:
        process.send_signal(signal.SIGINT)
        try:
            result['exit_code'] = process.wait(timeout=20.0)
        except subprocess.TimeoutExpired:
            process.kill()
            result['exit_code'] = process.wait()
        executor.shutdown()
        spinner.join(timeout=5.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        log.close()
    result['frames_processed'] = len(latencies)
    result['latencies_s'] = latencies
    result['core_ms'] = core_ms
    return result


def trial_specs(count: int, seed: int, folder: str) -> list[str]:
    """Paths of ``count`` specs: random lying objects, every :data:`PRISM_EVERY`-th an upright
    prism of config/objects/ (in turn)."""
    prisms = [path for path in sorted(glob.glob(config_path('objects', '*.json')))
              if getattr(load_spec(path), 'standing', False)]
    rng = np.random.default_rng(seed)
    paths = []
    for index in range(count):
        if index % PRISM_EVERY == PRISM_EVERY - 1:
            paths.append(prisms[(index // PRISM_EVERY) % len(prisms)])
            continue
        document = library.random_lying(rng, index)
        document['name'] = f'soak{index}_{document["name"]}'
        path = os.path.join(folder, document['name'] + '.json')
        with open(path, 'w', encoding='utf-8') as stream:
            json.dump(document, stream)
        paths.append(path)
    return paths


def trials_soak(count: int, seed: int, log_dir: str) -> dict:
    with open(config_path('trials.yaml'), encoding='utf-8') as stream:
        setup = yaml.safe_load(stream)
    paths = trial_specs(count, seed, tempfile.mkdtemp(prefix='soak_specs_'))
    results, memory, shared, died = [], {}, {}, ''
    runner = trials.Trials(setup, 1 + (os.getpid() + 7) % 200, log_dir, seed)
    try:
        for index, path in enumerate(paths):
            trials.progress(index, count, f'trial {os.path.basename(path)}')
            results.append(runner.run(path, None, None))
            done = index + 1
            if done in (1, WARM_UP_TRIALS, count) or done % MEMORY_EVERY == 0:
                figures = {name: trials.memory_kb(p.pid) for name, p in runner.processes.items()}
                memory[done] = {name: kb['VmRSS'] for name, kb in figures.items()}
                shared[done] = {name: kb['RssShmem'] for name, kb in figures.items()}
    except (trials.NodeDiedError, TimeoutError) as error:
        died = str(error)
    finally:
        runner.close()
    return {'results': results, 'memory_kb': memory, 'shared_kb': shared, 'died': died}


def _growth(before: int, after: int) -> str:
    return f'{before} -> {after} kB ({100.0 * (after - before) / before:+.1f} %)'


def report_detector(result: dict, rate_hz: float) -> None:
    latencies = np.array(result['latencies_s']) * 1e3
    sent, processed = result['frames_sent'], result['frames_processed']
    print(f'detector at {rate_hz:g} Hz: {sent} frames sent, {processed} processed, '
          f'{sent - processed} dropped')
    if len(latencies):
        median, p95, worst = np.percentile(latencies, [50, 95, 100])
        print(f'  latency from the image stamp: median {median:.1f} ms, p95 {p95:.1f} ms, '
              f'max {worst:.1f} ms')
        median, p95 = np.percentile(result['core_ms'], [50, 95])
        print(f"  of which the core's timing_ms.total: median {median:.1f} ms, p95 {p95:.1f} ms")
    memory = result['memory_kb']
    if 'warm' in memory and 'end' in memory:
        print(f'  resident memory after {WARM_UP_FRAMES} frames -> end: '
              f'{_growth(memory["warm"], memory["end"])}')
    crash = 'yes' if result['died'] else 'none' if result['exit_code'] == 0 else 'on Ctrl-C'
    print(f'  crash: {crash} (exit code {result["exit_code"]}; log in detector.log)')


def report_trials(result: dict) -> None:
    results = result['results']
    failures = collections.Counter(r['phase_reached'] for r in results if not r['success'])
    times = [r['time_s'] for r in results]
    print(f'closed loop: {len(results)} trials run, '
          f'{sum(r["success"] for r in results)} succeeded, median '
          f'{np.median(times) if times else 0.0:.1f} s per trial')
    print('  failures by phase reached: '
          + (', '.join(f'{phase} {n}' for phase, n in failures.most_common()) or 'none'))
    memory, shared = result['memory_kb'], result['shared_kb']
    if memory:
        first, last = min(memory), max(memory)
        start = WARM_UP_TRIALS if first < WARM_UP_TRIALS < last else first
        for name in memory[last]:
            since_first = (f'; from trial {first}: '
                           f'{_growth(memory[first][name], memory[last][name])}'
                           if start != first else '')
            print(f'  {name} resident memory after trial {start} -> {last}: '
                  f'{_growth(memory[start][name], memory[last][name])}{since_first}; by trial: '
                  + ', '.join(f'{n} {memory[n][name] // 1024} MB' for n in sorted(memory)))
            print('    of which shared memory (the DDS segments it touched), MB by trial: '
                  + ', '.join(f'{n} {shared[n][name] // 1024}' for n in sorted(shared)))
    print(f'  crash: {result["died"] or "none"}')


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--frames', type=int, default=10_000)
    parser.add_argument('--rate', type=float, default=10.0, help='camera rate (Hz)')
    parser.add_argument('--trials', type=int, default=200)
    parser.add_argument('--seed', type=int, default=5)
    arguments = parser.parse_args()
    os.environ.update(trials.environment(1 + os.getpid() % 200))
    for line in stray_nodes():
        print(f'warning: a node process is already running, the figures will be perturbed: '
              f'{line}', flush=True)
    log_dir = tempfile.mkdtemp(prefix='soak_')
    print(f'logs in {log_dir}', flush=True)
    if arguments.frames > 0:
        result = detector_soak(arguments.frames, arguments.rate, arguments.seed, log_dir)
        report_detector(result, arguments.rate)
        sys.stdout.flush()
    if arguments.trials > 0:
        trials_dir = os.path.join(log_dir, 'trials')
        os.makedirs(trials_dir)
        report_trials(trials_soak(arguments.trials, arguments.seed, trials_dir))
    return 0


if __name__ == '__main__':
    sys.exit(main())
