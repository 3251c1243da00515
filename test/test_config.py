"""Parameter table, validation and ROS parameter YAML loading."""
import pytest

from grasp_vision.config import PARAMETERS, DetectorConfig, check_value, load_params_file


def test_defaults_are_in_range_and_floats_are_floats():
    for spec in PARAMETERS:
        assert spec.low <= spec.default <= spec.high
        assert check_value(spec.name, spec.default) is None
        assert isinstance(spec.default, int) == spec.is_integer


@pytest.mark.parametrize('name, value', [('friction_coefficient', -0.1),
                                         ('friction_coefficient', 'x'),
                                         ('max_grasps', 2.5), ('max_grasps', True),
                                         ('finger_width_m', 5.0), ('no_such', 1.0)])
def test_bad_values_are_rejected_with_a_reason(name, value):
    reason = check_value(name, value)
    assert reason and name in reason


def test_config_rejects_out_of_range():
    with pytest.raises(ValueError, match='curvature_threshold'):
        DetectorConfig(curvature_threshold=0.0)


def test_minimal_region_is_finger_plus_both_tolerances():
    assert DetectorConfig().min_region_length_m == pytest.approx(0.028)


@pytest.mark.parametrize('section', ['/**', 'detector'])
def test_params_file_sections(tmp_path, section):
    path = tmp_path / 'params.yaml'
    path.write_text(f'{section}:\n  ros__parameters:\n    friction_coefficient: 0.3\n'
                    '    max_grasps: 4\n    other_node_param: 1\n')
    config = load_params_file(str(path))
    assert config.friction_coefficient == 0.3 and config.max_grasps == 4


def test_node_section_overrides_wildcard(tmp_path):
    path = tmp_path / 'params.yaml'
    path.write_text('/**:\n  ros__parameters:\n    finger_width_m: 0.03\n'
                    'detector:\n  ros__parameters:\n    finger_width_m: 0.01\n')
    assert load_params_file(str(path)).finger_width_m == 0.01


def test_shipped_defaults_match_the_table(request):
    root = request.config.rootpath
    assert load_params_file(str(root / 'config' / 'detector.yaml')) == DetectorConfig()


def test_params_file_out_of_range_is_an_error(tmp_path):
    path = tmp_path / 'params.yaml'
    path.write_text('/**:\n  ros__parameters:\n    friction_coefficient: 9.0\n')
    with pytest.raises(ValueError, match='friction_coefficient'):
        load_params_file(str(path))
