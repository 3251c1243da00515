"""grasp_vision.node.HandOverExecutor: each ready callback goes to the thread pool once; and
Ctrl-C ends a node spinning it without an interrupt inside a callback (CtrlCShutsDown)."""
import signal
import subprocess
import sys
import threading
import time

import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup  # noqa: E402
from std_msgs.msg import Empty  # noqa: E402

from grasp_vision import node as node_module  # noqa: E402
from grasp_vision.node import CtrlCShutsDown, HandOverExecutor  # noqa: E402

MESSAGES = 150


def submissions_and_deliveries(executor_class) -> tuple[int, int]:
    """Messages at 100 Hz to a subscription of a mutually exclusive group while another
    Python thread computes (as a capture does beside its node's callbacks): how many tasks
    the executor handed to its pool, and how many messages arrived."""
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('hand_over_test', context=context)
    received = []
    node.create_subscription(Empty, 'ticks', received.append, MESSAGES,
                             callback_group=MutuallyExclusiveCallbackGroup())
    publisher = node.create_publisher(Empty, 'ticks', MESSAGES)
    executor = executor_class(num_threads=3, context=context)
    executor.add_node(node)
    submitted = []
    pool_submit = executor._executor.submit
    executor._executor.submit = lambda *args: submitted.append(1) or pool_submit(*args)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    done = threading.Event()

    def compute() -> None:
        while not done.is_set():
            sum(range(1000))

    worker = threading.Thread(target=compute, daemon=True)
    worker.start()
    try:
        deadline = time.monotonic() + 30.0
        while node.count_subscribers('ticks') < 1 and time.monotonic() < deadline:
            time.sleep(0.01)
        for _ in range(MESSAGES):
            publisher.publish(Empty())
            time.sleep(0.01)
        while len(received) < MESSAGES and time.monotonic() < deadline:
            time.sleep(0.01)
    finally:
        done.set()
        executor.shutdown()
        spinner.join(timeout=10.0)
        worker.join(timeout=10.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return len(submitted), len(received)


def test_each_message_is_handed_to_the_pool_once_while_another_thread_computes():
    submitted, received = submissions_and_deliveries(HandOverExecutor)
    assert received == MESSAGES
    # A task handed over again only when no pool thread started it within HANDOVER_WAIT_S;
    # rclpy 7.1's MultiThreadedExecutor: 614 submissions for these 150 messages (measured).
    assert submitted <= 1.3 * MESSAGES, submitted


def test_the_first_ctrl_c_is_left_to_rclpy_and_a_second_one_interrupts(monkeypatch):
    installed = [node_module.SignalHandlerOptions.ALL]
    monkeypatch.setattr(node_module, 'get_current_signal_handlers_options',
                        lambda: installed[0])
    previous = signal.getsignal(signal.SIGINT)
    with CtrlCShutsDown() as handler:
        assert signal.getsignal(signal.SIGINT) is handler
        handler(signal.SIGINT, None)  # rclpy's handler shuts the context down
        with pytest.raises(KeyboardInterrupt):
            handler(signal.SIGINT, None)
    assert signal.getsignal(signal.SIGINT) is previous
    installed[0] = node_module.SignalHandlerOptions.NO  # before rclpy.init, after shutdown
    with CtrlCShutsDown() as handler, pytest.raises(KeyboardInterrupt):
        handler(signal.SIGINT, None)


def test_off_the_main_thread_the_handler_is_left_alone():
    seen = []

    def enter_elsewhere():
        with CtrlCShutsDown():
            seen.append(signal.getsignal(signal.SIGINT))

    worker = threading.Thread(target=enter_elsewhere)
    worker.start()
    worker.join(timeout=10.0)
    assert seen and not isinstance(seen[0], CtrlCShutsDown)


TAKES_ON_THE_SPIN_THREAD = """
import rclpy
from sensor_msgs.msg import JointState
from grasp_vision.node import run_node


def factory():
    node = rclpy.create_node('takes_on_the_spin_thread')
    publisher = node.create_publisher(JointState, 'busy', 50)
    message = JointState(name=[f'joint_{i}' for i in range(20000)])
    node.create_subscription(JointState, 'busy', lambda _: None, 50)
    node.create_timer(0.0002, lambda: publisher.publish(message))
    node.create_timer(0.1, lambda: print('spinning', flush=True))
    return node


run_node(factory, ['takes_on_the_spin_thread'], 'takes_on_the_spin_thread', print, threads=2)
"""


def test_ctrl_c_while_messages_are_taken_on_the_spin_thread_ends_the_node_normally():
    """The planner died at a test's end, SIGINT landing in pybind11's conversion of a message
    its spin thread was taking (RuntimeError: Unable to convert call argument '0'); with
    Python's default handler, 5 of 10 such nodes did (messages of 20 000 joint names, whose
    conversion runs Python code)."""
    for attempt in range(6):
        process = subprocess.Popen([sys.executable, '-c', TAKES_ON_THE_SPIN_THREAD], text=True,
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        try:
            assert process.stdout.readline() == 'spinning\n'
            time.sleep(0.05 * attempt)
            process.send_signal(signal.SIGINT)
            _, errors = process.communicate(timeout=30)
        finally:
            process.kill()
        assert process.returncode == 0 and 'Traceback' not in errors, errors
