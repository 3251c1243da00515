"""``grasp_tool``: talk to a running grasp_vision graph without the ``ros2`` command.

    grasp_tool goal [--rank N] [--cancel-after S] [--action /planner/execute_grasp]
    grasp_tool reset [--service /sim_bridge/reset]
    grasp_tool echo [--count N] [--topic /grasp_candidates] [--json]

``goal`` sends an ``ExecuteGrasp`` goal and prints each feedback and the result (what
``ros2 action send_goal --feedback`` does); ``--cancel-after S`` cancels it S seconds after
its first feedback. ``reset`` calls a ``std_srvs/Trigger`` service (the simulator's reset).
``echo`` prints the next ``N`` candidate messages, as a one-line summary each or, with
``--json``, as the candidates document of ``detect_image --json``. The tool joins the graph of
its environment (``ROS_DOMAIN_ID`` and the rest, as the nodes were started). Exit status 0
when the goal succeeded or the call and echo got their answers, 1 when not, 2 on bad
arguments.
"""
from __future__ import annotations

import argparse
import json
import sys
import time

TIMEOUT_S = 30.0  # for a server or a message to appear


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='grasp_tool', description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest='command', required=True)
    goal = commands.add_parser('goal', help='send an ExecuteGrasp goal, print its feedback')
    goal.add_argument('--rank', type=int, default=-1, help="-1: the planner's choice")
    goal.add_argument('--cancel-after', type=float, metavar='S',
                      help='cancel S seconds after the first feedback')
    goal.add_argument('--action', default='/planner/execute_grasp')
    goal.add_argument('--timeout', type=float, default=300.0, help='seconds for the result')
    reset = commands.add_parser('reset', help='call a Trigger service (the sim reset)')
    reset.add_argument('--service', default='/sim_bridge/reset')
    echo = commands.add_parser('echo', help='print grasp candidates as they arrive')
    echo.add_argument('--count', type=int, default=1)
    echo.add_argument('--topic', default='/grasp_candidates')
    echo.add_argument('--json', action='store_true', help='print the candidates documents')
    return parser


def _spin_until(node, executor, condition, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not condition():
        executor.spin_once(timeout_sec=0.05)
    return condition()


def _goal(node, executor, arguments) -> int:
    from action_msgs.msg import GoalStatus
    from rclpy.action import ActionClient

    from grasp_vision_interfaces.action import ExecuteGrasp

    client = ActionClient(node, ExecuteGrasp, arguments.action)
    if not client.wait_for_server(timeout_sec=TIMEOUT_S):
        print(f'grasp_tool: no action server {arguments.action}', file=sys.stderr)
        return 1
    first: list[float] = []

    def on_feedback(message) -> None:
        first.append(time.monotonic())
        print(f'feedback: {message.feedback.phase}: {message.feedback.message}', flush=True)

    sent = client.send_goal_async(ExecuteGrasp.Goal(rank=arguments.rank),
                                  feedback_callback=on_feedback)
    if not _spin_until(node, executor, sent.done, TIMEOUT_S):
        print(f'grasp_tool: {arguments.action} did not answer the goal in {TIMEOUT_S:.0f} s',
              file=sys.stderr)
        return 1
    if not sent.result().accepted:
        print('grasp_tool: goal rejected (a capture is running, or the rank is below -1)',
              file=sys.stderr)
        return 1
    handle = sent.result()
    result = handle.get_result_async()
    if arguments.cancel_after is not None:
        _spin_until(node, executor, lambda: first or result.done(), arguments.timeout)
        if not result.done():
            _spin_until(node, executor, result.done, arguments.cancel_after)
            if not result.done():
                handle.cancel_goal_async()
                print('cancel requested', flush=True)
    if not _spin_until(node, executor, result.done, arguments.timeout):
        print(f'grasp_tool: no result in {arguments.timeout:.0f} s', file=sys.stderr)
        return 1
    answer = result.result()
    names = {GoalStatus.STATUS_SUCCEEDED: 'SUCCEEDED', GoalStatus.STATUS_ABORTED: 'ABORTED',
             GoalStatus.STATUS_CANCELED: 'CANCELED'}
    outcome = answer.result
    print(f'result: {names.get(answer.status, answer.status)} success={outcome.success} '
          f'strategy={outcome.strategy} phase={outcome.phase}: {outcome.message}')
    return 0 if outcome.success else 1


def _reset(node, executor, arguments) -> int:
    from std_srvs.srv import Trigger

    client = node.create_client(Trigger, arguments.service)
    if not client.wait_for_service(timeout_sec=TIMEOUT_S):
        print(f'grasp_tool: no service {arguments.service}', file=sys.stderr)
        return 1
    future = client.call_async(Trigger.Request())
    if not _spin_until(node, executor, future.done, TIMEOUT_S):
        print(f'grasp_tool: {arguments.service} did not answer', file=sys.stderr)
        return 1
    print(f'success={future.result().success}: {future.result().message}')
    return 0 if future.result().success else 1


def _echo(node, executor, arguments) -> int:
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from grasp_vision.candidates import stamp_text
    from grasp_vision.candidates_msg import CandidatesError, message_to_document
    from grasp_vision_interfaces.msg import GraspCandidates

    seen: list = []
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(GraspCandidates, arguments.topic, seen.append, qos)
    printed = 0
    while printed < arguments.count:
        if not _spin_until(node, executor, lambda done=printed: len(seen) > done, TIMEOUT_S):
            print(f'grasp_tool: no message on {arguments.topic} in {TIMEOUT_S:.0f} s',
                  file=sys.stderr)
            return 1
        message = seen[printed]
        printed += 1
        try:
            document = message_to_document(message)
        except CandidatesError as error:
            print(f'inconsistent candidates: {error}')
            continue
        if arguments.json:
            print(json.dumps(document), flush=True)
            continue
        best = document['grasps'][0] if document['grasps'] else None
        stamp = message.header.stamp
        print(f"{stamp_text(stamp.sec, stamp.nanosec)} {message.header.frame_id}: "
              f"{len(document['objects'])} objects, {len(document['grasps'])} grasps"
              + (f"; best {best['kind']} ({best['guarantee']}) of object {best['object_id']}, "
                 f"mu_min {best['mu_min']:.3f}" if best else ''), flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    arguments = build_parser().parse_args(argv)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('grasp_tool', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        command = {'goal': _goal, 'reset': _reset, 'echo': _echo}[arguments.command]
        return command(node, executor, arguments)
    except KeyboardInterrupt:
        return 1
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


if __name__ == '__main__':
    sys.exit(main())
