"""Hand files with hostile values are refused with a reason (PyBullet segfaulted on a joint
named twice or an empty name; NaN lengths gave NaN joint states; short limits IndexError)."""
import copy

import pytest
import yaml

from grasp_executor import hands

BARRETT = yaml.safe_load(open(hands.default_hand_config('barrett'), encoding='utf-8'))
UNITS = yaml.safe_load(open(hands.default_hand_config('finger_units'), encoding='utf-8'))
NAN = float('nan')


def edited(document: dict, path: tuple, value) -> dict:
    document = copy.deepcopy(document)
    parent = document
    for key in path[:-1]:
        parent = parent[key]
    parent[path[-1]] = value
    return document


def write(tmp_path, document) -> str:
    path = tmp_path / 'hand.yaml'
    path.write_text(yaml.safe_dump(document))
    return str(path)


def test_the_shipped_hand_files_load():
    assert hands.load_barrett(hands.default_hand_config('barrett')).knuckle == 0.05
    assert hands.load_finger_units(hands.default_hand_config('finger_units')).rod_length \
        == 0.2


@pytest.mark.parametrize('path, value, reason', [
    (('joints', 'spread'), ['bh_j11_joint', 'bh_j11_joint'], 'used twice'),
    (('joints', 'proximal'), ['', 'b', 'c'], 'non-empty joint names'),
    (('joints', 'proximal'), [1, 2, 3], 'non-empty joint names'),
    (('joints', 'distal'), ['bh_j12_joint', 'x', 'y'], 'used twice'),
    (('links', 'proximal_m'), NAN, 'proximal_m'),
    (('links', 'width_m'), -0.02, 'width_m'),
    (('links', 'distal_m'), 1e9, 'distal_m'),
    (('palm', 'height_m'), True, 'height_m'),
    (('palm', 'finger_bases_m'), [[NAN, 0.0], [0.0, 0.0], [0.02, 0.0]], 'finger_bases_m'),
    (('palm', 'finger_bases_m'), [[0.0, 0.0]], 'finger_bases_m'),
    (('limits', 'spread'), [3.0, 0.0], 'not below'),
    (('limits', 'distal'), [0.0], 'limits distal'),
    (('limits', 'proximal'), [0.0, NAN], 'limits proximal'),
    (('max_effort', 'proximal'), -2.5, 'max_effort proximal'),
    (('max_effort',), {}, 'spread'),
    (('distal_coupling',), 'x', 'distal_coupling'),
])
def test_a_bad_barrett_file_is_refused_with_the_reason(tmp_path, path, value, reason):
    with pytest.raises(ValueError, match=reason):
        hands.load_barrett(write(tmp_path, edited(BARRETT, path, value)))


@pytest.mark.parametrize('path, value, reason', [
    (('tip_radius_m',), NAN, 'tip_radius_m'),
    (('rod_length_m',), 0.0, 'rod_length_m'),
    (('max_effort_n',), -40.0, 'max_effort_n'),
    (('limits',), [[0.1, -0.1], [-0.05, 0.15], [-0.06, 0.06]], 'not below'),
    (('limits',), [[0.1, 0.2]], 'three'),
    (('units',), [], 'two units'),
    (('units', 1, 'joints'), ['fu1_x_joint', 'a', 'b'], 'used twice'),
    (('units', 0, 'home_m'), [0.0, 0.0], 'home_m'),
])
def test_a_bad_finger_unit_file_is_refused_with_the_reason(tmp_path, path, value, reason):
    with pytest.raises(ValueError, match=reason):
        hands.load_finger_units(write(tmp_path, edited(UNITS, path, value)))
