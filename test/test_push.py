"""Pushes that make room (grasp_executor/push.py): which push, its phases, the moved
candidates (ROS-free, no physics), and one push in the simulator."""
import json
import math
import os
import pathlib
import sys

import numpy as np
import pytest

from grasp_executor import direct, hands, push
from grasp_executor.configuration import tip_offsets
from grasp_executor.geometry import directions_to_plane, pixels_to_plane
from grasp_vision.candidates import (
    CandidateContact,
    CandidateContour,
    CandidateGrasp,
    CandidateObject,
    Candidates,
)
from sim_bridge import world

ROOT = pathlib.Path(__file__).resolve().parents[1]
MODEL = hands.load_barrett(str(ROOT / 'config' / 'barrett_bh8_282.yaml'))
RADIUS = MODEL.link_width / 2


def square(centre, side=0.04, clockwise=False):
    x, y = centre
    h = side / 2
    ring = np.array([[x - h, y - h], [x + h, y - h], [x + h, y + h], [x - h, y + h]])
    return ring[::-1] if clockwise else ring


@pytest.mark.parametrize('clockwise', [False, True])
def test_outline_samples_lie_on_it_with_their_normals_inward(clockwise):
    ring = square((0.1, -0.2), clockwise=clockwise)
    samples = list(push._outline_samples(ring))
    assert len(samples) == pytest.approx(0.16 / push.SAMPLE_M, abs=1)
    for point, inward in samples:
        half = np.abs(point - (0.1, -0.2))
        assert max(half) == pytest.approx(0.02, abs=1e-12)  # on the square's boundary
        assert np.linalg.norm(inward) == pytest.approx(1.0)
        if min(half) < 0.02 - push.SAMPLE_M:  # away from a corner: the face's inward normal
            axis = int(np.argmax(half))
            assert inward[axis] == pytest.approx(-np.sign(point[axis] - (0.1, -0.2)[axis]))


def test_the_middle_of_three_squares_in_a_row_goes_out_of_the_row():
    # 4 cm squares 1.5 cm apart along x. The middle one cannot go along the row (its tip
    # would come down in a 1.5 cm gap); moved by (tx, ty), its gap to the neighbour at
    # (+-5.5, 0) cm is hypot(max(5.5 -+ tx - 4, 0), max(|ty| - 4, 0)): only a push along y
    # past the neighbours' 4 cm gains anything, 3.35 cm for 7 cm straight out.
    outlines = {k: [square((0.055 * (k - 1), 0.0))] for k in range(3)}
    pushes = push.candidate_pushes(outlines, 1, np.zeros(2), RADIUS)
    assert pushes
    for gap, length, contact, direction in pushes:
        tx, ty = length * direction
        expected = min(math.hypot(max(0.055 - s * tx - 0.04, 0.0), max(abs(ty) - 0.04, 0.0))
                       for s in (1, -1))
        assert gap == pytest.approx(min(expected, push.ENOUGH_GAP_M), abs=1e-6)
        assert gap > 0.015 and abs(direction[1]) > math.cos(push.CONE_RAD)
        start = contact - (RADIUS + push.STANDOFF_M) * direction
        for other in (0, 2):
            assert push.material_distance(start[None], outlines[other])[0] >= (
                RADIUS + direct.NEIGHBOUR_CLEARANCE_M)
    best_gap, length, _, direction = pushes[0]
    assert length == 0.07 and best_gap == max(p[0] for p in pushes)
    assert best_gap == pytest.approx(math.hypot(0.015, 0.03), abs=0.002)


def test_no_push_shoves_an_object_into_its_neighbour():
    # B lies 1.5 cm to the right of A: pushes of A to the right would close the gap, and
    # the tip cannot come down between them to push A to the left.
    outlines = {0: [square((0.0, 0.0))], 1: [square((0.055, 0.0))]}
    pushes = push.candidate_pushes(outlines, 0, np.zeros(2), RADIUS)
    assert pushes
    assert all(direction[0] < math.sin(push.CONE_RAD) + 1e-9 for _, _, _, direction in pushes)
    assert all(gap > 0.015 for gap, *_ in pushes)


def test_a_lower_friction_narrows_the_pushes_to_its_cone():
    outlines = {k: [square((0.055 * (k - 1), 0.0))] for k in range(3)}
    wide = push.candidate_pushes(outlines, 1, np.zeros(2), RADIUS)
    narrow = push.candidate_pushes(outlines, 1, np.zeros(2), RADIUS, cone_rad=0.1)
    assert 0 < len(narrow) < len(wide)
    assert all(abs(direction[1]) >= math.cos(0.1) for *_, direction in narrow)
    assert any(abs(direction[1]) < math.cos(0.1) for *_, direction in wide)


def test_nothing_to_gain_on_an_open_table():
    outlines = {0: [square((0.0, 0.0))], 1: [square((0.2, 0.0))]}
    assert push.candidate_pushes(outlines, 0, np.zeros(2), RADIUS) == []


def test_the_phases_put_the_pushing_tip_where_planned_and_the_others_high():
    contact, direction = np.array([0.03, -0.01]), np.array([0.6, 0.8])
    top = 0.02
    phases = push.push_phases(MODEL, contact, direction, 0.05, top, 0.3)
    assert [p.name for p in phases] == ['approach', 'descend', 'push', 'release', 'retreat']
    joints = phases[0].targets['joints']
    angles = [joints[name] for name in MODEL.proximal_joints]
    assert angles == [push.CURL_RAD, push.CURL_RAD, 0.0]
    assert all(joints[name] == 0.0 for name in MODEL.spread_joints)

    def tips(phase):
        palm = phase.targets['palm']
        return tip_offsets(MODEL, angles, 0.0, palm[3]) + np.array(palm[:3])
    start = contact - (RADIUS + push.STANDOFF_M) * direction
    low = push.push_height(MODEL, top)
    assert low == pytest.approx(max(0.01, direct.tip_floor(MODEL) + 0.002))
    np.testing.assert_allclose(tips(phases[1])[push.PUSHER], [*start, low], atol=1e-12)
    end = start + (push.STANDOFF_M + 0.05) * direction
    np.testing.assert_allclose(tips(phases[2])[push.PUSHER], [*end, low], atol=1e-12)
    np.testing.assert_allclose(tips(phases[3])[push.PUSHER][:2],
                               end - push.BACK_OFF_M * direction, atol=1e-12)
    assert phases[0].targets['palm'][2] == phases[4].targets['palm'][2] == 0.3
    # F1 and F2 curled: their tips 11 cm - 1.2 cm above the pushing one
    assert (tips(phases[1])[:2, 2] > low + 0.09).all()
    # the palm behind the pushing tip, its +x along the push
    palm = np.array(phases[1].targets['palm'][:2])
    assert (start - palm) @ direction > 0.05


def test_moved_candidates_move_the_object_on_its_plane_and_nothing_else():
    camera, top = world.overhead_camera(), 0.02
    k, position, rotation = camera.k, np.array(camera.position), camera.optical_rotation()

    def px(points):
        return camera.project(np.column_stack([points, np.full(len(points), top)]))
    ring = square((0.01, 0.02))
    other = square((0.1, 0.0))
    contact = CandidateContact(px(ring[:1])[0], np.array([0.6, 0.8]), px(ring[:2]), 0.002)
    grasp = CandidateGrasp(0, 0, 'squeeze', 0.3, 1.0, (contact, contact, contact))
    candidates = Candidates(
        objects=(CandidateObject(0, (CandidateContour('outer', px(ring)),),
                                 centroid_px=px(np.array([[0.01, 0.02]]))[0]),
                 CandidateObject(1, (CandidateContour('outer', px(other)),))),
        grasps=(grasp,), width=640, height=480)
    shift = np.array([0.03, -0.02])
    moved = push.moved_candidates(candidates, 0, shift, k, position, rotation, top)

    def plane(pixels):
        return pixels_to_plane(np.asarray(pixels).reshape(-1, 2), k, position, rotation,
                               top)[:, :2]
    np.testing.assert_allclose(plane(moved.objects[0].outer), ring + shift, atol=1e-9)
    np.testing.assert_allclose(plane(moved.objects[0].centroid_px), [[0.04, 0.0]], atol=1e-9)
    np.testing.assert_array_equal(moved.objects[1].outer, candidates.objects[1].outer)
    after = moved.grasps[0].contacts[0]
    np.testing.assert_allclose(plane(after.point_px), ring[:1] + shift, atol=1e-9)
    np.testing.assert_allclose(plane(after.region_px), ring[:2] + shift, atol=1e-9)
    before_way = directions_to_plane(contact.point_px[None], contact.direction[None], k,
                                     position, rotation, top)
    after_way = directions_to_plane(after.point_px[None], after.direction[None], k,
                                    position, rotation, top)
    np.testing.assert_allclose(after_way, before_way, atol=1e-6)
    assert after.tolerance_m == 0.002


def test_a_push_in_the_simulator_makes_room_in_a_cluster():
    # Three dev objects 1.1-2.1 cm from each other: no grasp is reachable; the push moves one
    # out, and the next frame has a grasp of it.
    sys.path.insert(0, str(ROOT / 'bench'))
    import clear_table_bench as bench

    from grasp_vision.config import load_params_file
    from sim_bridge import bodies
    from sim_bridge.objects import spec_from_document
    with open(ROOT / 'test' / 'data' / 'cluster_dev_scene.json', encoding='utf-8') as stream:
        documents = json.load(stream)['objects']
    config = load_params_file(os.path.join(bench.ROOT, 'config', 'detector.yaml'))
    thickness = float(np.mean([d['thickness_m'] for d in documents]))
    config = bench.dataclasses.replace(config, object_plane_depth_m=0.6 - thickness,
                                       friction_coefficient=0.6)
    sim = world.SimWorld()
    try:
        placed = [sim.add_object(spec_from_document(d)) for d in documents]
        sim.step(0.5)

        def rests():
            return {b: bodies.body_pose(sim.bullet, sim.client, b)[0] for b in placed}
        before = rests()
        assert bench.attempt(sim, before, thickness, config, 0.6, 'detector', True, None, 'a',
                             [], pushes=False)[0] == 'no plan'
        outcome, message, _ = bench.attempt(sim, before, thickness, config, 0.6, 'detector',
                                            True, None, 'b', [])
        assert outcome == 'pushed', message
        after = rests()
        moved = sorted(float(np.hypot(*(after[b][:2] - before[b][:2]))) for b in placed)
        assert moved[-1] > 0.04 and moved[-2] < 0.01
        outcome, message, body = bench.attempt(sim, after, thickness, config, 0.6, 'detector',
                                               True, None, 'c', [])
        assert outcome == 'picked', message
    finally:
        sim.close()
