"""Faults during a capture, through the three nodes' topics (SPEC 6): the object knocked
away, a finger jammed, the simulator reset, the detector gone, two ExecuteGrasp goals at
once. The planner fails or refuses with the phase and the reason, opens the hand, and the
next goal works; a goal cancelled while it runs ends CANCELED with the hand opened."""
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
pytest.importorskip('pybullet')
from action_msgs.msg import GoalStatus  # noqa: E402
from closed_loop import ClosedLoop  # noqa: E402
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from grasp_vision_interfaces.action import ExecuteGrasp  # noqa: E402

OPEN_RAD = 0.15  # proximal joints below this: the hand is open
JAMMED_RAD = 0.8  # where a finger is jammed (flexed)


@pytest.fixture()
def loop():
    running = ClosedLoop('overhead', [Parameter('object', value='box')])
    yield running
    running.close()


def when_phase(loop, name: str, timeout: float = 240.0) -> None:
    """Wait until the capture running reports phase ``name``."""
    count = len(loop.statuses)
    assert loop.wait_for(lambda: any(s.values[1].value == name and s.message == 'running'
                                     for s in loop.statuses[count:]), timeout), name


def proximal_angles(loop) -> np.ndarray:
    names, positions, _, _ = loop.sim.hand.joint_states()
    return np.array([positions[names.index(n)] for n in loop.planner.barrett.proximal_joints])


def reset_and_wait_for_candidates(loop) -> None:
    """Reset the simulator; wait until the planner holds candidates of the new scene: the
    second document to arrive after the robot's clock went back (the first may come from a
    frame rendered before the reset), and a fresh one."""
    planner = loop.planner
    before = planner.robot_time()
    assert loop.call(loop.reset_client).success
    assert loop.wait_for(lambda: planner.robot_time() < before, 60.0)
    documents = [planner.candidates]

    def fresh() -> bool:
        if planner.candidates is not documents[-1]:
            documents.append(planner.candidates)
        return len(documents) > 2 and planner.robot_time() - planner.candidates_stamp < 0.6

    assert loop.wait_for(fresh, 60.0)


def assert_failed_and_opened(loop, response, phases, reason: str, fingers=slice(None)) -> None:
    """The answer and the last error status name one of ``phases`` and the ``reason``; the
    ``fingers`` (proximal joints) are open."""
    assert not response.success and reason in response.message, response.message
    error = next(s for s in reversed(loop.statuses) if s.level == DiagnosticStatus.ERROR)
    assert error.values[1].value in phases and reason in error.message, error
    assert error.values[1].value in response.message
    assert (proximal_angles(loop)[fingers] < OPEN_RAD).all(), proximal_angles(loop)


def execute_started_on_phase(loop, phase: str, fault):
    """Send an ExecuteGrasp goal, run ``fault()`` once the capture reaches ``phase``, return
    the goal's result."""
    loop.ready()
    handle = loop.send_goal()
    assert handle.accepted
    when_phase(loop, phase)
    fault()
    return loop.result(handle)[1]


def test_two_goals_at_once_one_is_turned_away_the_other_captures(loop):
    loop.ready()
    futures = [loop.client.send_goal_async(ExecuteGrasp.Goal()) for _ in range(2)]
    assert loop.wait_for(lambda: all(f.done() for f in futures), 30.0)
    handles = [f.result() for f in futures]
    outcomes = [loop.result(h) if h.accepted else (None, None) for h in handles]
    succeeded = [result for _, result in outcomes if result is not None and result.success]
    assert len(succeeded) == 1, [r.message for _, r in outcomes if r is not None]
    other = next(k for k, (_, result) in enumerate(outcomes) if result is not succeeded[0])
    # rejected at once, or (both accepted before either ran) aborted when it started
    assert not handles[other].accepted or (
        outcomes[other][0] == GoalStatus.STATUS_ABORTED
        and outcomes[other][1].message == 'rejected: a capture is running')
    assert loop.lowest_point() > 0.08


def test_a_goal_cancelled_at_its_first_feedback_ends_canceled_and_the_next_one_works(loop):
    loop.ready()
    feedback = []
    handle = loop.send_goal(feedback=lambda message: feedback.append(message.feedback))
    assert handle.accepted
    assert loop.wait_for(lambda: feedback, 30.0)
    cancelled = time.monotonic()
    handle.cancel_goal_async()
    status, result = loop.result(handle, timeout=30.0)
    assert time.monotonic() - cancelled < 10.0
    assert status == GoalStatus.STATUS_CANCELED and not result.success
    assert 'cancelled' in result.message
    assert (proximal_angles(loop) < OPEN_RAD).all(), proximal_angles(loop)
    reset_and_wait_for_candidates(loop)
    phases = []
    loop.ready()
    handle = loop.send_goal(feedback=lambda message: phases.append(message.feedback.phase))
    status, result = loop.result(handle)
    assert status == GoalStatus.STATUS_SUCCEEDED and result.success, result.message
    assert len(set(phases)) >= 3, phases
    assert loop.lowest_point() > 0.08


def test_an_object_knocked_away_in_the_lift_fails_the_capture_and_the_next_one_works(loop):
    def knock_away():
        loop.in_sim_thread(lambda: loop.sim.world.bullet.resetBasePositionAndOrientation(
            loop.sim.body, [0.3, -0.25, 0.02], [0.0, 0.0, 0.0, 1.0],
            physicsClientId=loop.sim.world.client))

    response = execute_started_on_phase(loop, 'lift', knock_away)
    assert_failed_and_opened(loop, response, ('lift', 'hold'), 'no longer held')
    reset_and_wait_for_candidates(loop)
    response = loop.execute()
    assert response.success, response.message
    assert loop.lowest_point() > 0.08


def test_a_jammed_finger_fails_before_closing_the_others_open_and_the_next_capture_works(loop):
    joint = loop.planner.barrett.proximal_joints[0]

    def jam():
        bullet, client, hand = loop.sim.world.bullet, loop.sim.world.client, loop.sim.hand
        link = hand.joints[joint]
        base = bullet.getBasePositionAndOrientation(hand.body, physicsClientId=client)
        finger = bullet.getLinkState(hand.body, link, physicsClientId=client)[:2]
        relative = bullet.multiplyTransforms(*bullet.invertTransform(*base), *finger)
        jammed = bullet.createConstraint(hand.body, -1, hand.body, link, bullet.JOINT_FIXED,
                                         [0, 0, 0], relative[0], [0, 0, 0], relative[1],
                                         physicsClientId=client)
        bullet.changeConstraint(jammed, maxForce=1000.0, physicsClientId=client)

    loop.in_sim_thread(lambda: loop.sim.hand.set_targets({joint: JAMMED_RAD}))
    assert loop.wait_for(lambda: abs(proximal_angles(loop)[0] - JAMMED_RAD) < 0.02, 30.0)
    loop.in_sim_thread(jam)
    response = loop.execute()
    assert joint in response.message
    assert_failed_and_opened(loop, response, ('descend',), 'blocked', fingers=slice(1, None))
    reset_and_wait_for_candidates(loop)  # a new hand, without the jam
    response = loop.execute()
    assert response.success, response.message


def test_a_simulator_reset_in_the_lift_fails_the_capture_and_the_next_one_works(loop):
    response = execute_started_on_phase(loop, 'lift',
                                        lambda: loop.reset_client.call_async(Trigger.Request()))
    assert_failed_and_opened(loop, response, ('lift',), 'reset')
    planner = loop.planner
    assert loop.wait_for(lambda: planner.candidates is not None
                         and planner.robot_time() - planner.candidates_stamp < 0.6, 60.0)
    response = loop.execute()
    assert response.success, response.message
    assert loop.lowest_point() > 0.08


def test_without_the_detector_a_capture_finishes_and_the_next_is_refused_until_it_is_back(
        loop):
    def stop_detector():
        # On the detector's own executor thread, between callbacks; destroyed once the
        # callbacks of the wait that was under way have run.
        loop.in_sim_thread(lambda: loop.world_executor.remove_node(loop.detector))
        loop.in_sim_thread(lambda: None)
        loop.detector.destroy_node()

    response = execute_started_on_phase(loop, 'close', stop_detector)
    assert response.success, response.message
    before = loop.planner.robot_time()
    assert loop.call(loop.reset_client).success
    assert loop.wait_for(lambda: loop.planner.robot_time() < before, 30.0)
    time.sleep(1.0)
    status, response = loop.result(loop.send_goal())
    assert status == GoalStatus.STATUS_ABORTED
    assert not response.success and response.message.startswith('plan:'), response.message
    loop.detector = loop.new_detector()
    loop.world_executor.add_node(loop.detector)
    planner = loop.planner
    assert loop.wait_for(lambda: planner.candidates is not None
                         and planner.robot_time() - planner.candidates_stamp < 0.6, 60.0)
    response = loop.execute()
    assert response.success, response.message


@pytest.fixture()
def real_time_loop():
    """:func:`loop` with the simulator at real time: the probes' reactions to touch take
    wall time, and at the loop's 2.5 they came 2.5 times later in the sim, which a loaded
    suite stretched further (one fresh clone's run dropped the box)."""
    running = ClosedLoop('overhead', [Parameter('object', value='box'),
                                      Parameter('real_time_factor', value=1.0)])
    yield running
    running.close()


def test_an_object_shifted_15_mm_after_the_plan_is_found_by_touch_and_lifted(real_time_loop):
    """The object moves 15 mm across its squeeze once the plan is made: a fingertip lands on
    it or closes on nothing, the pads tell, the palm is corrected (capture/status and the
    feedback say so) and the box is lifted."""
    loop = real_time_loop
    from sim_bridge import bodies
    feedback = []
    loop.ready()
    count = len(loop.statuses)
    handle = loop.send_goal(feedback=lambda message: feedback.append(message.feedback))
    assert handle.accepted
    when_phase(loop, 'approach')
    sim = loop.sim
    loop.in_sim_thread(lambda: bodies.nudge(sim.world.bullet, sim.world.client, sim.body,
                                            0.0, 0.015, 0.0))
    status, result = loop.result(handle)
    corrections = [s for s in loop.statuses[count:] if s.message == 'corrected']
    assert corrections, [s.message for s in loop.statuses[count:]]
    assert any('palm corrected' in f.message for f in feedback)
    assert result.success and status == GoalStatus.STATUS_SUCCEEDED, result.message
    assert loop.lowest_point() > 0.05  # lifted
