"""Direct-capture planning and phase execution logic (ROS-free, no physics)."""
import math
import pathlib
from collections import Counter

import numpy as np
import pytest

from grasp_executor import configuration, direct, executor, hands
from grasp_executor.capture import Phase
from grasp_vision.candidates import (
    CandidateContour,
    CandidateObject,
    Candidates,
    TablePlane,
    grasp_from_document,
    object_from_document,
)
from sim_bridge import world

MODEL = hands.load_barrett(str(pathlib.Path(__file__).resolve().parents[1] / 'config'
                               / 'barrett_bh8_282.yaml'))


def test_contact_angle_inverts_the_finger_reach():
    for angle in (0.1, 0.4, 0.8):
        centre = direct.tip_centre(MODEL, angle)[0]
        assert direct.contact_angle(MODEL, centre + MODEL.link_width / 2) == pytest.approx(
            angle, abs=1e-6)
        assert direct.contact_angle(MODEL, centre - MODEL.link_width / 2, -1) == pytest.approx(
            angle, abs=1e-6)  # an extending finger touches with the back of its tip
    assert direct.contact_angle(MODEL, 0.001) == 0.0
    # straight finger: the tip centre is a tip radius short of the finger's length
    assert direct.tip_centre(MODEL, 0.0) == pytest.approx(
        (0.0, MODEL.proximal + MODEL.distal - MODEL.link_width / 2))


def test_two_fingers_against_one_share_the_squeeze():
    found = configuration.Configuration((0.0, 0.0, 0.3), 0.0, (0, 1, 2), (0.04, 0.04, 0.05), 0.1)
    weights = direct.force_weights(MODEL, found)
    assert [weights[n] for n in MODEL.proximal_joints] == pytest.approx([0.5, 0.5, 1.0])


def typed(document: dict) -> Candidates:
    """The candidates of a test document, whose grasps may name objects it leaves out
    (objects without an outline to keep clear of)."""
    return Candidates(tuple(object_from_document(o) for o in document.get('objects', [])),
                      tuple(grasp_from_document(g) for g in document['grasps']))


def _grasp_on(camera, top, palm, spread, reach, half_px=10.0, tolerance_m=None, **fields):
    """Contacts (3, 2) and closing directions (3, 2) of the level-palm configuration (``palm``,
    ``spread``, ``reach``) and its candidates-document grasp (rank 0, score 0.8, object 0,
    unless ``fields`` say otherwise) seen by ``camera`` on the plane ``top``: regions
    ``half_px`` either side of each contact, each verified for ``tolerance_m`` if given."""
    starts, directions = configuration.closing_lines(MODEL, palm, spread)
    points = starts + np.array(reach)[:, None] * directions
    pixels = camera.project(np.column_stack([points, np.full(3, top)]))
    ahead = camera.project(np.column_stack([points + 0.005 * directions, np.full(3, top)]))
    image_directions = (ahead - pixels) / np.linalg.norm(ahead - pixels, axis=1, keepdims=True)
    sideways = np.column_stack([-image_directions[:, 1], image_directions[:, 0]])
    verified = {} if tolerance_m is None else {'tolerance_m': tolerance_m}
    contacts = [{'point_px': p.tolist(), 'direction': d.tolist(), **verified,
                 'region_px': [(p - half_px * t).tolist(), (p + half_px * t).tolist()]}
                for p, d, t in zip(pixels, image_directions, sideways, strict=True)]
    return points, directions, {'rank': 0, 'score': 0.8, 'object_id': 0, 'kind': 'squeeze',
                                'mu_min': 0.2, **fields, 'contacts': contacts}


def _known_grasp(camera, top):
    """:func:`_grasp_on` of a known reachable configuration."""
    return _grasp_on(camera, top, (0.01, -0.02, 0.4), math.pi / 3, (0.06, 0.06, 0.06))


def test_weight_shares_are_the_centroids_barycentric_coordinates():
    corners = np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 0.1]])
    assert direct.weight_shares(corners, [0.1 / 3, 0.1 / 3]) == pytest.approx([1 / 3] * 3)
    # beyond the hypotenuse: the right-angle corner's friction presses down
    assert direct.weight_shares(corners, [0.1, 0.1]) == pytest.approx([-1.0, 1.0, 1.0])
    in_line = np.array([[0.0, 0.0], [0.05, 0.0], [0.1, 0.0]])
    assert np.isinf(direct.weight_shares(in_line, [0.05, 0.05])).all()


def test_the_plan_prefers_a_triplet_around_the_centre_of_mass():
    camera, top = world.overhead_camera(), 0.02
    points, _, grasp = _known_grasp(camera, top)
    inside = camera.project(np.array([[*points.mean(axis=0), top]]))[0]
    outside = camera.project(np.array([[*(points[0] + 3 * (points[0] - points.mean(axis=0))),
                                        top]]))[0]
    def dot(centre):  # a one-pixel outline at the centroid, clear of every finger
        return [{'kind': 'outer', 'points_px': (centre + [[0, 0], [1, 0], [0, 1]]).tolist()}]

    document = {'objects': [{'id': 0, 'centroid_px': outside.tolist(), 'contours': dot(outside)},
                            {'id': 1, 'centroid_px': inside.tolist(), 'contours': dot(inside)}],
                'grasps': [grasp, {**grasp, 'rank': 1, 'score': 0.5, 'object_id': 1}]}
    plan = direct.plan_direct(typed(document), camera.k, np.array(camera.position),
                              camera.optical_rotation(), MODEL, 0.4, top)
    assert plan is not None and plan.rank == 1


def _square_px(camera, centre, top, half=0.01):
    """The outer contour (pixels) of a square of half-side ``half`` (m) round ``centre``
    (world x, y) on the plane ``top``."""
    corners = np.array(centre) + half * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])
    return [{'kind': 'outer', 'points_px': camera.project(
        np.column_stack([corners, np.full(4, top)])).tolist()}]


def _with_neighbour(camera, top, grasp, points, behind):
    """Candidates of ``grasp`` (object 0, a small square at the contacts' centre) beside a
    2 cm square neighbour (object 1) ``behind`` (m) back from contact 0 along the way its
    finger comes (None: no neighbour)."""
    centre = points.mean(axis=0)
    objects = [{'id': 0, 'centroid_px': camera.project(np.array([[*centre, top]]))[0].tolist(),
                'contours': _square_px(camera, centre, top, 0.002)}]
    if behind is not None:
        way = (points[0] - centre) / np.linalg.norm(points[0] - centre)
        where = points[0] + behind * way
        objects.append({'id': 1, 'centroid_px': camera.project(
            np.array([[*where, top]]))[0].tolist(), 'contours': _square_px(camera, where, top)})
    return typed({'objects': objects, 'grasps': [grasp]})


def test_no_fingertip_comes_down_on_or_beside_a_neighbour():
    camera, top = world.overhead_camera(), 0.02
    points, directions, grasp = _known_grasp(camera, top)
    arguments = (camera.k, np.array(camera.position), camera.optical_rotation(), MODEL, 0.4,
                 top)
    assert direct.plan_direct(_with_neighbour(camera, top, grasp, points, None), *arguments)
    # The finger reaches contact 0 along directions[0], from farther out: its tip's way runs
    # back from the contact by a tip radius (10 mm), the preshape clearance (12 mm) and the
    # distal link (10 mm), 10 + 5 mm wide on each side. A square 2 cm across whose near
    # side is 25 mm out lies on it; one whose near side is 60 mm out is clear of it.
    way = -directions[0]
    assert (points[0] - points.mean(axis=0)) @ way > 0  # "out" is the finger's way
    for behind, clear in ((0.035, False), (0.07, True)):
        rejected = Counter()
        plan = direct.plan_direct(_with_neighbour(camera, top, grasp, points, behind),
                                  *arguments, rejected=rejected, hand_search=False)
        assert (plan is not None) == clear
        if not clear:
            assert rejected == {'collision with a neighbour': 1}


def test_beside_a_neighbour_a_finger_descends_closer_to_its_contact():
    camera, top = world.overhead_camera(), 0.02
    points, _, grasp = _known_grasp(camera, top)
    arguments = (camera.k, np.array(camera.position), camera.optical_rotation(), MODEL, 0.4,
                 top)
    # The way back from contact 0 reaches 10 + c + 10 mm, 15 mm wide: 47 mm at the full
    # clearance c = 12 mm, 43 at 8. A neighbour whose near side is 45 mm out leaves 8.
    candidates = _with_neighbour(camera, top, grasp, points, 0.055)
    plan = direct.plan_direct(candidates, *arguments)
    outlines = direct.objects_on_plane(candidates, *arguments[:3], top)
    assert direct.preshape_clearances(MODEL, plan.configuration, (outlines[1],)) == (
        0.008, 0.012, 0.012)
    finger = plan.configuration.fingers[0]
    preshape = plan.phases[1].targets['joints'][MODEL.proximal_joints[finger]]
    reach = plan.configuration.reach[0]
    assert preshape == pytest.approx(direct.contact_angle(MODEL, reach - 0.008))


def test_a_failed_pick_sends_its_object_to_the_back_of_the_order():
    camera, top = world.overhead_camera(), 0.02
    points, _, grasp = _known_grasp(camera, top)
    candidates = _with_neighbour(camera, top, grasp, points, 0.07)
    arguments = (candidates, camera.k, np.array(camera.position), camera.optical_rotation(),
                 top)
    centres = direct.centroids_on_plane(*arguments)
    assert direct.pickable_objects(centres, []) is None  # nothing failed: any object
    near = centres[0] + [direct.FAILED_NEAR_M * 0.9, 0.0]
    assert direct.pickable_objects(centres, [near]) == [1]
    far = centres[0] + [direct.FAILED_NEAR_M * 1.1, 0.0]
    assert direct.pickable_objects(centres, [far]) == [0, 1]  # a pick elsewhere failed
    assert direct.pickable_objects(centres, [centres[0], centres[1]]) is None  # all again


def test_a_named_object_is_picked_even_when_another_ranks_first():
    camera, top = world.overhead_camera(), 0.02
    points, _, grasp = _known_grasp(camera, top)
    shifted = camera.project(np.column_stack([points + [0.2, 0.0], np.full(3, top)]))
    other = {**grasp, 'rank': 1, 'score': 0.5, 'object_id': 1,
             'contacts': [{**c, 'point_px': p.tolist(), 'region_px': [
                 (np.array(q) + p - c['point_px']).tolist() for q in c['region_px']]}
                 for c, p in zip(grasp['contacts'], shifted, strict=True)]}
    candidates = typed({'grasps': [grasp, other]})
    arguments = (camera.k, np.array(camera.position), camera.optical_rotation(), MODEL, 0.4,
                 top)
    assert direct.plan_direct(candidates, *arguments).rank == 0
    assert direct.plan_direct(candidates, *arguments, pickable={1}).rank == 1
    assert direct.plan_direct(candidates, *arguments, pickable={0, 1}).rank == 0
    assert direct.plan_direct(candidates, *arguments, pickable={7}, hand_search=False) is None


def _spread_out(grasp: dict, rank: int, factor: float = 4.0) -> dict:
    """``grasp`` with its contacts moved ``factor`` times as far from their mean: beyond the
    hand's reach."""
    pixels = np.array([c['point_px'] for c in grasp['contacts']])
    mean = pixels.mean(axis=0)
    contacts = [{**c, 'point_px': (mean + factor * (p - mean)).tolist(),
                 'region_px': [(mean + factor * (np.array(q) - mean)).tolist()
                               for q in c['region_px']]}
                for c, p in zip(grasp['contacts'], pixels, strict=True)]
    return {**grasp, 'rank': rank, 'score': 0.9 - 0.01 * rank, 'contacts': contacts}


@pytest.mark.parametrize('guarantee', ['point', 'reduced', 'region'])
def test_below_the_region_tier_the_more_level_triplet_is_planned(guarantee, monkeypatch):
    camera, top = world.overhead_camera(), 0.02
    arguments = (camera.k, np.array(camera.position), camera.optical_rotation(), MODEL, 0.4,
                 top)
    # rank 0: unequal reaches, which only a tilted palm brings level; rank 1: even reaches,
    # a level palm, the same reachability margin, a lower score
    tilted = _grasp_on(camera, top, (0.0, 0.0, 0.0), 0.2, (0.03, 0.03, 0.07), 2.0, 0.002,
                       rank=0, score=0.9, guarantee=guarantee)[2]
    level = _grasp_on(camera, top, (0.01, -0.02, 0.4), math.pi / 3, (0.06,) * 3, 2.0, 0.002,
                      rank=1, score=0.8, guarantee=guarantee)[2]
    alone = [direct.plan_direct(typed({'grasps': [g]}), *arguments, hand_search=False)
             for g in (tilted, level)]
    assert math.hypot(*alone[0].configuration.tilt) > 0.1
    assert alone[1].configuration.tilt == (0.0, 0.0)
    assert alone[0].configuration.margin == pytest.approx(alone[1].configuration.margin,
                                                          abs=1e-3)
    both = typed({'grasps': [tilted, level]})
    plan = direct.plan_direct(both, *arguments, hand_search=False)
    # 0.1 of score against 2 x 0.1 rad of tilt: the level one below the region tier
    assert plan.rank == (0 if guarantee == 'region' else 1)
    monkeypatch.setattr(direct, 'PALM_TILT_WEIGHT', 0.0)
    assert direct.plan_direct(both, *arguments, hand_search=False).rank == 0


def test_later_ranks_are_planned_only_when_no_earlier_batch_is_reachable():
    camera, top = world.overhead_camera(), 0.02
    _, _, grasp = _known_grasp(camera, top)
    far = [_spread_out(grasp, rank) for rank in range(direct.PLAN_BATCH)]
    later = [{**grasp, 'rank': rank, 'score': 0.5} for rank in range(direct.PLAN_BATCH,
                                                                       direct.PLAN_BATCH + 2)]
    arguments = (camera.k, np.array(camera.position), camera.optical_rotation(), MODEL, 0.4,
                 top)
    plan = direct.plan_direct(typed({'grasps': far + later}), *arguments)
    assert plan is not None and plan.rank == direct.PLAN_BATCH
    far[-1] = {**grasp, 'rank': direct.PLAN_BATCH - 1, 'score': 0.1}
    plan = direct.plan_direct(typed({'grasps': far + later}), *arguments)
    assert plan.rank == direct.PLAN_BATCH - 1  # the first batch has one: later ones wait


def test_a_stop_ends_the_planning_at_its_next_solve_and_a_silent_one_changes_nothing():
    camera, top = world.overhead_camera(), 0.02
    _, _, grasp = _known_grasp(camera, top)
    document = typed({'grasps': [_spread_out(grasp, 0), {**grasp, 'rank': 1}]})
    arguments = (camera.k, np.array(camera.position), camera.optical_rotation(), MODEL, 0.4,
                 top)
    asked = []

    def stop():
        asked.append(True)
        return len(asked) > 3

    with pytest.raises(configuration.SearchStoppedError):
        direct.plan_direct(document, *arguments, stop=stop)
    assert len(asked) == 4  # asked before each solve: the fourth answer ended it
    plan = direct.plan_direct(document, *arguments, stop=lambda: False)
    assert plan is not None and plan.rank == 1


def test_a_plan_from_candidates_built_on_a_known_configuration():
    camera = world.overhead_camera()
    top = 0.02
    points, directions, grasp = _known_grasp(camera, top)
    document = typed({'grasps': [grasp]})
    plan = direct.plan_direct(document, camera.k, np.array(camera.position),
                              camera.optical_rotation(), MODEL, 0.4, top)
    assert plan is not None and plan.rank == 0
    # each contact may move along its region, within REGION_FRACTION of its 10 px half-length
    half = 10 * (camera.position[2] - top) / camera.focal_px
    moved = np.linalg.norm(plan.contacts - points, axis=1)
    assert (moved <= direct.REGION_FRACTION * half + 1e-4).all()
    assert np.abs(np.sum((plan.contacts - points) * directions, axis=1)).max() < 1e-4
    assert [p.name for p in plan.phases] == ['approach', 'descend', 'close', 'lift', 'hold']
    close, lift = plan.phases[2].targets['palm'], plan.phases[3].targets['palm']
    assert lift[2] - close[2] == pytest.approx(0.10)
    found = plan.configuration
    spread, yaw = found.spread, found.palm[2]

    def tip_heights(phase, angles):
        offsets = configuration.tip_offsets(MODEL, angles, spread, yaw, found.tilt)
        return phase.targets['palm'][2] + offsets[:, 2]

    # a 2 cm object: the tip centres at contact level within the allowed spread (the hand
    # tilted if need be), the lowest as low as the table allows
    heights = tip_heights(plan.phases[2], plan.phases[1].conditions['contact_angles'])
    floor = MODEL.link_width / 2 + direct.TABLE_CLEARANCE_M
    assert heights.min() == pytest.approx(floor)
    assert plan.phases[2].conditions['tip_height_m'] == pytest.approx(floor)
    assert np.ptp(heights) <= direct.LEVEL_TIP_SPREAD_M + 1e-6
    preshape = plan.phases[1]
    opened = [preshape.targets['joints'][name] for name in MODEL.proximal_joints]
    assert tip_heights(preshape, opened).min() - MODEL.link_width / 2 >= \
        direct.TABLE_CLEARANCE_M - 1e-9


def test_a_tilted_plan_brings_its_fingertips_level_onto_the_contacts():
    starts, directions = configuration.closing_lines(MODEL, (0.0, 0.0, 0.0), 0.2)
    points = starts + np.array([0.03, 0.03, 0.07])[:, None] * directions
    found = configuration.find_configuration(MODEL, points, directions, mu=0.4,
                                             max_tip_spread=0.002)
    assert found is not None and found.tilt != (0.0, 0.0)
    phases = direct.capture_phases(MODEL, found, 0.02, 0.3, 0.1)
    palm = phases[2].targets['palm']
    assert all(p.targets['palm'][4:] == found.tilt for p in phases)
    angles = phases[1].conditions['contact_angles']
    yaw = found.palm[2]
    tilted = np.array(palm[:3]) + configuration.tip_offsets(MODEL, angles, found.spread, yaw,
                                                            found.tilt)
    level = configuration.tip_offsets(MODEL, angles, found.spread, yaw)[:, :2] + found.palm[:2]
    np.testing.assert_allclose(tilted[:, 2], phases[2].conditions['tip_height_m'], atol=1e-5)
    # levelling stretches the tips' triangle by 1 / cos(tilt) along its slope (here at most
    # 2.1 mm), taken up by the close phase, which drives each finger until it touches
    stretch = np.ptp(level, axis=0).max() * (1 / math.cos(math.hypot(*found.tilt)) - 1)
    assert stretch < 0.003
    np.testing.assert_allclose(tilted[:, :2], level, atol=stretch)


class FakeRobot:
    """Fingers that stop (effort jumps) at given proximal angles; others move freely."""

    def __init__(self, stops):
        self.stops, self.positions, self.moves, self.caps = stops, {}, [], []

    def move(self, palm, joints, efforts=None):
        self.moves.append((palm, dict(joints)))
        self.caps.append(dict(efforts or {}))
        for name in MODEL.proximal_joints:
            target = joints.get(name, 0.0)
            self.positions[name] = min(target, self.stops.get(name, math.inf))

    def joints(self):
        efforts = {name: 2.5 if self.positions.get(name, 0.0) >= self.stops.get(name, math.inf)
                   else 0.05 for name in MODEL.proximal_joints}
        return dict(self.positions), efforts

    def wait(self, seconds):
        pass


def phases(closing_limit=1.0):
    palm = (0.0, 0.0, 0.13, 0.0)
    closed = {name: closing_limit for name in MODEL.proximal_joints}
    return [direct.Phase('approach', {'palm': (0.0, 0.0, 0.3, 0.0), 'joints': {}}),
            direct.Phase('descend', {'palm': palm, 'joints': {}}),
            direct.Phase('close', {'palm': palm, 'joints': closed},
                         {'force_weights': {'bh_j32_joint': 1.0, 'bh_j12_joint': 0.5,
                                            'bh_j22_joint': 0.5}}),
            direct.Phase('lift', {'palm': (0.0, 0.0, 0.23, 0.0), 'joints': closed})]


def test_fingers_close_until_contact_then_squeeze_by_their_weights():
    stops = {'bh_j12_joint': 0.2, 'bh_j22_joint': 0.3, 'bh_j32_joint': 0.25}
    robot = FakeRobot(stops)
    settings = executor.ExecutionSettings()
    ok, phase, _ = executor.execute(robot, phases(), MODEL.proximal_joints, settings)
    assert ok and phase == 'lift'
    palm, held = robot.moves[-1]
    assert palm[2] == pytest.approx(0.23)  # lifted with the squeeze held
    for name, stop in stops.items():
        weight = 1.0 if name == 'bh_j32_joint' else 0.5
        assert held[name] == pytest.approx(stop + settings.squeeze_rad * weight, abs=0.021)


def test_each_finger_squeezes_at_its_effort_cap_from_its_contact_on():
    stops = {'bh_j12_joint': 0.2, 'bh_j22_joint': 0.3, 'bh_j32_joint': 0.25}
    caps = {'bh_j12_joint': 1.0, 'bh_j22_joint': 1.5, 'bh_j32_joint': 2.5}
    plan = phases()
    plan[2].conditions['squeeze_efforts'] = caps
    robot = FakeRobot(stops)
    ok, _, _ = executor.execute(robot, plan, MODEL.proximal_joints)
    assert ok
    capped = [i for i, c in enumerate(robot.caps) if c]
    first = {name: next(i for i in capped if name in robot.caps[i]) for name in caps}
    # F1 stops first (0.2 rad), then F3 (0.25), then F2 (0.3): capped in that order, each
    # from the move after the one in which it had contact
    assert first['bh_j12_joint'] < first['bh_j32_joint'] < first['bh_j22_joint']
    for name, index in first.items():
        assert robot.moves[index - 1][1][name] >= stops[name] - 1e-9
        assert robot.caps[index - 1].get(name) is None
    assert robot.caps[-1] == caps  # and held through the lift
    assert robot.moves[-1][0][2] == pytest.approx(0.23)


def test_squeeze_efforts_soften_the_balance_of_the_closing_forces():
    weights = {'bh_j12_joint': 0.25, 'bh_j22_joint': 0.5, 'bh_j32_joint': 1.0}
    caps = direct.squeeze_efforts(MODEL, weights)
    top = MODEL.max_effort['proximal']
    assert direct.SQUEEZE_BALANCE == 0.5
    assert caps == pytest.approx({'bh_j12_joint': top * 0.5, 'bh_j22_joint': top * 0.5 ** 0.5,
                                  'bh_j32_joint': top})


def test_a_finger_without_contact_fails_the_close_phase():
    robot = FakeRobot({'bh_j12_joint': 0.2, 'bh_j22_joint': 0.3})
    ok, phase, message = executor.execute(robot, phases(closing_limit=0.6),
                                          MODEL.proximal_joints)
    assert not ok and phase == 'close' and 'bh_j32_joint' in message


def test_a_finger_that_does_not_reach_its_preshape_fails_the_descend_as_blocked():
    robot = FakeRobot({'bh_j22_joint': 0.1})  # jammed at 0.1 rad
    preshaped = phases()
    preshape = {name: 0.4 for name in MODEL.proximal_joints}
    for index in (0, 1):
        preshaped[index] = direct.Phase(preshaped[index].name,
                                        {**preshaped[index].targets, 'joints': preshape})
    ok, phase, message = executor.execute(robot, preshaped, MODEL.proximal_joints)
    assert not ok and phase == 'descend' and message.startswith('bh_j22_joint did not reach')
    assert 'blocked' in message
    robot = FakeRobot({'bh_j22_joint': 0.35})  # within the tolerance: goes on to close
    ok, phase, _ = executor.execute(robot, preshaped, MODEL.proximal_joints)
    assert phase != 'descend'


def test_a_lift_that_leaves_the_object_behind_fails():
    robot = FakeRobot({'bh_j12_joint': 0.2, 'bh_j22_joint': 0.3, 'bh_j32_joint': 0.25})
    moves, lowered = robot.move, []

    def lift_without_the_object(palm, joints, efforts=None):
        if palm[2] <= 0.13 + 1e-9:
            lowered.append(palm)
        elif lowered:  # rising from the grasp height, the object stays behind
            robot.stops = {}
        moves(palm, joints, efforts)

    robot.move = lift_without_the_object
    ok, phase, message = executor.execute(robot, phases(), MODEL.proximal_joints)
    assert not ok and phase == 'lift' and 'no longer held' in message


class LaggingRobot(FakeRobot):
    """Fingers that trail their commands by ``lag`` rad."""

    def __init__(self, stops, lag):
        super().__init__(stops)
        self.lag = lag

    def move(self, palm, joints, efforts=None):
        super().move(palm, joints)
        for name in MODEL.proximal_joints:
            if name in joints and self.positions[name] < self.stops.get(name, math.inf):
                self.positions[name] = max(0.0, joints[name] - self.lag)


def test_the_palm_follows_the_lagging_fingers_not_their_commands():
    robot = LaggingRobot({'bh_j12_joint': 0.3, 'bh_j22_joint': 0.3, 'bh_j32_joint': 0.3}, 0.06)
    followed = []

    def palm_height(angles, tip_height):
        followed.append((dict(angles), dict(robot.positions)))
        return 0.13

    close = phases()
    close[2] = direct.Phase('close', close[2].targets,
                            {**close[2].conditions, 'tip_height_m': 0.011})
    executor.execute(robot, close, MODEL.proximal_joints, palm_height=palm_height)
    # every height asked for the fingers where they were, never where they were sent
    assert len(followed) > 5
    for angles, measured in followed:
        for name in MODEL.proximal_joints:
            assert angles[name] <= measured.get(name, 0.0) + 1e-12


class DistalLoadRobot(FakeRobot):
    """Once lifted, only F3 presses with its proximal joint; F1's distal joint carries the
    rest (``distal_effort`` N m); F2 has closed onto its command."""

    def __init__(self, distal_effort):
        super().__init__({'bh_j12_joint': 0.2, 'bh_j22_joint': 0.3, 'bh_j32_joint': 0.25})
        self.distal_effort, self.lowered, self.lifted = distal_effort, False, False

    def move(self, palm, joints, efforts=None):
        self.lowered = self.lowered or palm[2] <= 0.13 + 1e-9
        if self.lowered and palm[2] > 0.13 + 1e-9:  # rising from the grasp height
            self.lifted = True
            self.stops = {'bh_j32_joint': 0.25}
        super().move(palm, joints)

    def joints(self):
        positions, efforts = super().joints()
        if self.lifted:
            positions['bh_j12_joint'] = positions['bh_j22_joint'] = 10.0  # past any lag test
            efforts['bh_j13_joint'] = self.distal_effort
        return positions, efforts


@pytest.mark.parametrize('distal_effort, held', [(0.15, True), (0.01, False)])
def test_a_finger_whose_distal_joint_carries_the_load_is_pressing(distal_effort, held):
    robot = DistalLoadRobot(distal_effort)
    ok, phase, message = executor.execute(robot, phases(), MODEL.proximal_joints,
                                          distal_joints=MODEL.distal_joints)
    assert ok == held and phase == 'lift', message
    if not held:
        assert 'bh_j12_joint, bh_j22_joint closed onto their squeeze targets' in message


def test_batches_keep_one_guarantee_and_at_most_plan_batch_grasps():
    _, _, grasp = _known_grasp(world.overhead_camera(), 0.02)
    grasps = [grasp_from_document({**grasp, 'rank': k, 'guarantee': tier})
              for k, tier in enumerate(['region'] * 12 + ['point'] * 3 + ['reduced'] * 2)]
    batches = direct._batches(grasps)
    assert [len(b) for b in batches] == [direct.PLAN_BATCH, 2, 3, 2]
    for batch in batches:
        assert len({g.guarantee for g in batch}) == 1
    assert sum(batches, []) == grasps  # nothing lost, order kept


def test_the_measured_table_and_top_are_read_in_the_world():
    """A camera 0.6 m above the origin looking straight down sees the table plane
    n . p = -0.55 (n = -z of the optical frame, towards the camera): the table top is at
    world z = 0.05, and the largest object's measured height is the top's."""
    rotation = np.diag([1.0, -1.0, -1.0])  # optical x, y, z in the world: x, -y, -z
    table = TablePlane((0.0, 0.0, -1.0), -0.55, 0.0003)
    outline = ((0, 0), (100, 0), (100, 80), (0, 80))
    small = CandidateObject(0, (CandidateContour('outer', outline),), 4000.0, None, False,
                            0.03, 0.0001)
    large = CandidateObject(1, (CandidateContour('outer', outline),), 9000.0, None, False,
                            0.021, 0.0001)
    candidates = Candidates((small, large), table=table)
    table_z, top = direct.measured_geometry(candidates, np.array([0.0, 0.0, 0.6]), rotation)
    assert table_z == pytest.approx(0.05) and top == 0.021
    assert direct.measured_geometry(Candidates((small,)), np.zeros(3), rotation) == (0.0, None)


def test_a_plan_is_raised_onto_a_higher_table_whole():
    phases = [Phase('approach', {'palm': (0.1, 0.2, 0.3, 0.4, 0.0, 0.0), 'joints': {'a': 1.0}}),
              Phase('close', {'palm': (0.1, 0.2, 0.12, 0.4, 0.0, 0.0)},
                    {'tip_height_m': 0.01, 'senses': {'a': 1}})]
    moved = direct.raised(phases, 0.05)
    assert moved[0].targets['palm'] == pytest.approx((0.1, 0.2, 0.35, 0.4, 0.0, 0.0))
    assert moved[1].targets['palm'][2] == pytest.approx(0.17)
    assert moved[1].conditions == {'tip_height_m': pytest.approx(0.06), 'senses': {'a': 1}}
    assert moved[0].targets['joints'] == {'a': 1.0}
    assert phases[1].conditions['tip_height_m'] == 0.01  # the original is left as it was
    assert direct.raised(phases, 0.0) is phases


def test_each_object_is_seen_on_its_own_measured_top():
    """A camera 0.6 m above the origin looking straight down (f 500 px, centre (320, 240))
    sees pixel u = 420 on the ray x = 0.2 z: on a top h above the table at x = 0.2 (0.6 - h).
    Object 0 was measured 5 cm tall (x = 0.11), object 1 was not and takes the default 2 cm
    (x = 0.116)."""
    rotation = np.diag([1.0, -1.0, -1.0])
    k = np.array([[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]])
    outline = ((420, 240), (430, 240), (430, 250), (420, 250))
    tall = CandidateObject(0, (CandidateContour('outer', outline),), 100.0,
                           np.array([420.0, 240.0]), False, 0.05, 0.0001)
    unmeasured = CandidateObject(1, (CandidateContour('outer', outline),), 100.0,
                                 np.array([420.0, 240.0]))
    candidates = Candidates((tall, unmeasured))
    position = np.array([0.0, 0.0, 0.6])
    assert direct.object_top(candidates, 0, 0.02) == 0.05
    assert direct.object_top(candidates, 1, 0.02) == 0.02
    assert direct.object_top(candidates, 7, 0.02) == 0.02  # not among the objects
    outlines = direct.objects_on_plane(candidates, k, position, rotation, 0.02)
    centroids = direct.centroids_on_plane(candidates, k, position, rotation, 0.02)
    for object_id, x in ((0, 0.11), (1, 0.116)):
        assert outlines[object_id][0][0] == pytest.approx([x, 0.0])
        assert centroids[object_id] == pytest.approx([x, 0.0])
