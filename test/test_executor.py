"""grasp_vision.node.HandOverExecutor: each ready callback goes to the thread pool once."""
import threading
import time

import pytest

rclpy = pytest.importorskip('rclpy')
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup  # noqa: E402
from std_msgs.msg import Empty  # noqa: E402

from grasp_vision.node import HandOverExecutor  # noqa: E402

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
