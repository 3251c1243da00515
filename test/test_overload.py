"""The detector process under overload: 640x480 frames at 100 Hz for 60 s over DDS (SPEC 6).

It must keep working on the newest frame (the latency of its answers from the image stamp
stays bounded, and does not grow), drop what it cannot process, and not grow its memory.
Memory is sampled once a second after a warm-up. A leak grows it steadily, in both halves of
the run; a buffer that grows once under load (a CI run saw one step of 10 MB, 7.8 %, then
none; a 240 s run here has steps of at most 1 MB) grows it in one half only.
The detector runs as its own process (``python -m grasp_vision.node``), as on a robot.
"""
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import CameraInfo, Image  # noqa: E402
from test_node import ring_message  # noqa: E402

from grasp_vision.node import IMAGE_QOS, LATCHED  # noqa: E402
from grasp_vision_interfaces.msg import GraspCandidates  # noqa: E402
from sim_bridge import trials  # noqa: E402

RATE_HZ = 100.0
DURATION_S = 60.0
WARM_UP_S = 15.0  # memory is sampled from here to the end
MEMORY_PERIOD_S = 1.0
HALF_GROWTH = 0.02  # a share of the resident memory after the warm-up
MAX_GROWTH = 0.25  # the most it may grow in all, steps included
LATENCY_BOUND_S = 0.5


def _stamp_s(stamp) -> float:
    return stamp['sec'] + 1e-9 * stamp['nanosec']


class Publisher(threading.Thread):
    """Publishes one frame every 1 / RATE_HZ s, stamped at publication, and camera info at
    10 Hz, until stopped."""

    def __init__(self, node):
        super().__init__(daemon=True)
        self.node = node
        self.image_pub = node.create_publisher(Image, 'image', IMAGE_QOS)
        self.info_pub = node.create_publisher(CameraInfo, 'camera_info',
                                              qos_profile_sensor_data)
        self.frame = ring_message()
        self.info = CameraInfo(width=640, height=480,
                               k=[600.0, 0.0, 319.5, 0.0, 600.0, 239.5, 0.0, 0.0, 1.0])
        self.info.header.frame_id = self.frame.header.frame_id
        self.sent = 0
        self.stop = threading.Event()

    def run(self):
        period = 1.0 / RATE_HZ
        next_time = time.monotonic()
        while not self.stop.is_set():
            now = self.node.get_clock().now().to_msg()
            if self.sent % 10 == 0:
                self.info.header.stamp = now
                self.info_pub.publish(self.info)
            self.frame.header.stamp = now
            self.image_pub.publish(self.frame)
            self.sent += 1
            next_time += period
            time.sleep(max(0.0, next_time - time.monotonic()))


def test_at_100_hz_the_detector_stays_on_the_newest_frame_and_its_memory_does_not_grow(
        tmp_path):
    log = open(tmp_path / 'detector.log', 'w', encoding='utf-8')
    detector = subprocess.Popen([sys.executable, '-m', 'grasp_vision.node'],
                                stdout=log, stderr=subprocess.STDOUT, env=os.environ.copy())
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('overload_test', context=context)
    answers, processed = [], []

    def on_candidates(message):
        now = node.get_clock().now().nanoseconds * 1e-9
        stamp = message.header.stamp
        answers.append((now, now - _stamp_s({'sec': stamp.sec, 'nanosec': stamp.nanosec})))

    def on_diagnostics(array):
        for status in array.status:
            values = {v.key: v.value for v in status.values}
            if status.name.startswith('detector') and 'frames_processed' in values:
                processed.append(int(values['frames_processed']))

    node.create_subscription(GraspCandidates, 'grasp_candidates', on_candidates, LATCHED)
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 10)
    publisher = Publisher(node)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + 30.0
        while publisher.image_pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert publisher.image_pub.get_subscription_count() > 0, log.name
        publisher.start()
        started = time.monotonic()
        memory = []  # resident kB, once a second from the warm-up
        while time.monotonic() - started < DURATION_S:
            executor.spin_once(timeout_sec=0.05)
            elapsed = time.monotonic() - started
            if elapsed > WARM_UP_S + MEMORY_PERIOD_S * len(memory):
                memory.append(trials.memory_kb(detector.pid)['VmRSS'])
        memory.append(trials.memory_kb(detector.pid)['VmRSS'])
        publisher.stop.set()
        publisher.join(timeout=5.0)
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert detector.poll() is None, 'the detector died'
    finally:
        publisher.stop.set()
        detector.send_signal(signal.SIGINT)
        code = detector.wait(timeout=20.0)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        log.close()
    assert code == 0, (tmp_path / 'detector.log').read_text()
    latencies = np.array([latency for _, latency in answers])
    times = np.array([at for at, _ in answers])
    print(f'overload: {publisher.sent} frames sent, {processed[-1] if processed else 0} '
          f'processed; latency median / p95 / max '
          f'{" / ".join(f"{v * 1e3:.0f}" for v in np.percentile(latencies, [50, 95, 100]))} ms;'
          f' resident {memory[0]} -> {memory[len(memory) // 2]} -> {memory[-1]} kB')
    assert len(latencies) > 200 and processed, 'too few answers'
    assert processed[-1] < publisher.sent * 0.9  # it drops what it cannot process
    assert latencies.max() < LATENCY_BOUND_S, np.percentile(latencies, [50, 95, 100])
    first, last = (latencies[times < times[0] + 10.0],
                   latencies[times > times[-1] - 10.0])
    assert np.median(last) < np.median(first) + 0.05  # no backlog building up
    warm, middle, end = memory[0], memory[len(memory) // 2], memory[-1]
    assert min(middle - warm, end - middle) < HALF_GROWTH * warm, memory  # no steady growth
    assert end < warm * (1.0 + MAX_GROWTH), memory
