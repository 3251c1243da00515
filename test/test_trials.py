"""run_trials' judge and scenes: pure parts (hand-checked)."""
import itertools
import json
import math

import numpy as np
import pytest

from grasp_executor import hands
from grasp_executor.configuration import tip_offsets
from sim_bridge import scenes, trials

MODEL = hands.load_barrett(hands.default_hand_config('barrett'))


def test_barrett_tips_follow_the_palm_tilt():
    """The plotted fingertips of a tilted hand are where the planner's model puts them (the
    level-palm formula, used before, misplaced them by up to 1.7 cm at this 0.22 rad tilt)."""
    palm = (0.01, -0.02, 0.1, 0.4, 0.12, -0.18)
    angles = {name: a for name, a in zip(MODEL.proximal_joints, (0.5, 0.7, 0.9), strict=True)}
    joints = {**angles, MODEL.spread_joints[0]: 0.8}
    found = trials.barrett_tips(MODEL, palm[:3], hands.palm_quaternion(palm), joints)
    expected = np.array(palm[:3]) + tip_offsets(MODEL, list(angles.values()), 0.8, 0.4,
                                                palm[4:])
    np.testing.assert_allclose(found, expected, atol=1e-12)


def test_slip_is_the_largest_move_relative_to_the_palm():
    palm = np.array([[0.0, 0.0, z] for z in (0.1, 0.12, 0.08, 0.1)])
    assert trials.slip(palm + [0.01, 0.0, 0.0], palm) == 0.0
    lagging = palm + [[0.0, 0.0, 0.0], [0.0, 0.0, -0.004], [0.0, 0.0, 0.003], [0.0, 0.0, 0.0]]
    assert trials.slip(lagging, palm) == pytest.approx(0.004)


def test_status_values_are_typed_for_the_trial_files():
    assert trials.typed_values({'rank': '3', 'palm_tilt_rad': '0.25', 'source': 'detector',
                                'ok': 'True', 'candidates_stamp': '2.500000000'}) == {
        'rank': 3, 'palm_tilt_rad': 0.25, 'source': 'detector', 'ok': True,
        'candidates_stamp': '2.500000000'}


def _specs(tmp_path, count):
    paths = []
    for k in range(count):
        side = 0.02 + 0.005 * k
        document = {'name': f'square{k}', 'outer': [[-side, -side], [side, -side],
                                                    [side, side], [-side, side]],
                    'thickness_m': 0.02, 'mass_kg': 0.05, 'friction': 0.6}
        path = tmp_path / f'square{k}.json'
        path.write_text(json.dumps(document))
        paths.append(str(path))
    return paths


def test_scenes_are_distinct_objects_apart_and_the_same_for_a_seed(tmp_path):
    paths = _specs(tmp_path, 5)
    drawn = trials.draw_scenes(paths, 3, 4, seed=2)
    assert drawn == trials.draw_scenes(paths, 3, 4, seed=2)
    assert drawn != trials.draw_scenes(paths, 3, 4, seed=3)
    for documents in drawn:
        names = [d['name'] for d in documents]
        assert len(set(n.rsplit('_', 1)[0] for n in names)) == 4  # distinct specs
        outlines = [scenes.world_outline(d) for d in documents]
        for i, j in itertools.combinations(range(4), 2):
            assert scenes.outline_gap(outlines[i], outlines[j]) >= scenes.GAP_RANGE_M[0] - 1e-6
        assert all(np.abs(o).max(axis=0).tolist() <= list(scenes.AREA_M) for o in outlines)
        # every object but the first lies within the largest gap of another one
        for i in range(1, 4):
            assert min(scenes.outline_gap(outlines[i], outlines[j]) for j in range(4)
                       if j != i) <= scenes.GAP_RANGE_M[1] + 1e-6


def test_the_scene_summary_counts_objects_attempts_and_stops():
    lines = [{'objects': ['a', 'b', 'c'], 'cleared': 3, 'attempts': 4, 'disturbed': 1,
              'pushes': 1, 'stop': 'cleared', 'time_s': 30.0},
             {'objects': ['d', 'e'], 'cleared': 1, 'attempts': 2, 'disturbed': 0,
              'stop': 'no candidate', 'time_s': 10.0}]
    summary = trials.summarise_scenes(lines)
    assert summary == {'scenes': 2, 'objects': 5, 'cleared': 4, 'cleared_rate': 0.8,
                       'attempts_per_object': 1.2, 'disturbed': 1, 'pushes': 1,
                       'stops': {'cleared': 1, 'no candidate': 1}, 'median_time_s': 20.0}


def test_outline_gaps_by_hand():
    unit = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert scenes.outline_gap(unit, unit + [3.0, 0.0]) == pytest.approx(2.0)
    assert scenes.outline_gap(unit, unit + [3.0, 4.0]) == pytest.approx(math.hypot(2, 3))
    assert scenes.outline_gap(unit, unit + [0.5, 0.5]) == 0.0  # overlapping
    assert scenes.outline_gap(unit, 0.2 + 0.5 * unit) == 0.0  # one inside the other
    turned = scenes.world_outline({'outer': unit.tolist()}, (2.0, 0.0, math.pi / 2))
    # about its centroid (0.5, 0.5), turned a quarter, moved to (2, 0)
    np.testing.assert_allclose(turned.min(axis=0), [1.5, -0.5], atol=1e-12)
