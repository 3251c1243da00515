"""Detector parameters: one table that the node, the CLI and the tests share.

Every parameter has a default, a description, a unit and an inclusive range. The node declares
them with ``ParameterDescriptor`` from :data:`PARAMETERS`; the CLI reads the same names from a
ROS parameter YAML. :class:`DetectorConfig` is the frozen result passed to the core. The value
checks (:func:`number_check`, :func:`choice_check`) serve the other nodes' parameters too;
:func:`config_path` finds the package's shipped files (parameters, hands, objects).
"""
from __future__ import annotations

import dataclasses
import os
import pathlib
from dataclasses import dataclass
from typing import Any

from grasp_vision.textfiles import load_yaml


@dataclass(frozen=True)
class ParameterSpec:
    """One detector parameter: name, default, description and inclusive range."""

    name: str
    default: float | int
    description: str
    low: float | int
    high: float | int

    @property
    def is_integer(self) -> bool:
        return isinstance(self.default, int)


PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec('friction_coefficient', 0.4,
                  'Conservative lower bound on the finger-object Coulomb friction coefficient; '
                  'only triplets with mu_min <= this value are published.', 0.01, 2.0),
    ParameterSpec('finger_width_m', 0.02,
                  'Width of a fingertip along the contour (m).', 0.001, 0.2),
    ParameterSpec('position_tolerance_m', 0.004,
                  'Finger positioning error to tolerate on each side of a contact (m).',
                  0.0, 0.05),
    ParameterSpec('curvature_threshold', 40.0,
                  'Finger adaptation criterion: largest contour curvature magnitude inside a '
                  'grasp region (1/m).', 0.1, 10000.0),
    ParameterSpec('object_plane_depth_m', 0.58,
                  'Distance from the camera to the object plane along the optical axis (m); '
                  "0.58 suits the simulator's overhead camera (0.6 m above the table, 2 cm "
                  'objects).',
                  0.01, 20.0),
    ParameterSpec('max_grasps', 20,
                  'Largest number of grasp triplets published per object, best first (the search '
                  'keeps at most 21: 7 per kind).', 1, 200),
    ParameterSpec('max_span_m', 0.12,
                  "Largest distance between the middles of two contact regions of one triplet: "
                  "the hand's span (m); 0 for no limit.", 0.0, 10.0),
    ParameterSpec('min_object_area_px', 400,
                  'Smallest segmented blob (px^2) treated as an object.', 16, 100_000_000),
    ParameterSpec('normal_margin_rad', 0.035,
                  'Angular safety margin subtracted from every friction cone half-angle for '
                  'the error of the estimated contour normals (rad).', 0.0, 0.5),
    ParameterSpec('smoothing_fraction', 0.25,
                  'Gaussian smoothing scale along the contour for curvature and normals, as a '
                  'fraction of the finger width.', 0.05, 2.0),
    ParameterSpec('contrast_threshold', 0.2,
                  'Segmentation threshold: colour distance from the table model in log-ratio '
                  'units, after discounting shadow-like darkening.', 0.02, 5.0),
    ParameterSpec('shadow_max_darkening', 0.3,
                  'Largest uniform darkening of the table (fraction of its brightness) that is '
                  'treated as shadow, not object.', 0.0, 0.95),
    ParameterSpec('background_mesh_cells', 0,
                  'Locally adaptive table brightness for photographs under uneven light: cells '
                  "of the correction's mesh along the image's longer side (0: the quadratic "
                  'table model alone; 8-16 suit photographs where objects cover less than half '
                  'of any neighbourhood a third of the frame across).', 0, 64),
)

SPECS: dict[str, ParameterSpec] = {spec.name: spec for spec in PARAMETERS}


@dataclass(frozen=True)
class DetectorConfig:
    """Validated detector parameters (SI units unless stated)."""

    friction_coefficient: float = 0.4
    finger_width_m: float = 0.02
    position_tolerance_m: float = 0.004
    curvature_threshold: float = 40.0
    object_plane_depth_m: float = 0.58
    max_grasps: int = 20
    max_span_m: float = 0.12
    min_object_area_px: int = 400
    normal_margin_rad: float = 0.035
    smoothing_fraction: float = 0.25
    contrast_threshold: float = 0.2
    shadow_max_darkening: float = 0.3
    background_mesh_cells: int = 0

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            reason = check_value(field.name, getattr(self, field.name))
            if reason:
                raise ValueError(reason)

    @property
    def min_region_length_m(self) -> float:
        """Shortest grasp region: one finger width plus the tolerance on both sides (m)."""
        return self.finger_width_m + 2.0 * self.position_tolerance_m

    def replace(self, **changes: Any) -> DetectorConfig:
        return dataclasses.replace(self, **changes)


def check_value(name: str, value: Any) -> str | None:
    """Return why ``value`` is not acceptable for parameter ``name``, or None if it is."""
    spec = SPECS.get(name)
    if spec is None:
        return f'unknown detector parameter {name!r}'
    reason = number_check(name, spec.low, spec.high)(value)
    if reason is None and spec.is_integer and not float(value).is_integer():
        return f'{name} must be an integer, got {value}'
    return reason


def number_check(name: str, low: float, high: float):
    """A check that ``value`` is a number (not a bool) in [low, high]; NaN is outside."""
    def check(value) -> str | None:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f'{name} must be a number, got {type(value).__name__}'
        if not low <= value <= high:
            return f'{name}={value} is outside [{low}, {high}]'
        return None
    return check


def choice_check(name: str, choices: tuple[str, ...]):
    """A check that ``value`` is one of ``choices``."""
    def check(value) -> str | None:
        if value not in choices:
            return f'{name} must be one of {", ".join(map(repr, choices))}, got {value!r}'
        return None
    return check


def config_from_mapping(values: dict[str, Any]) -> DetectorConfig:
    """Build a config from name -> value, ignoring names that are not detector parameters."""
    known = {}
    for name, value in values.items():
        if name in SPECS:
            known[name] = int(value) if SPECS[name].is_integer else float(value)
    return DetectorConfig(**known)


def load_params_file(path: str, node_name: str = 'detector') -> DetectorConfig:
    """Read a ROS 2 parameter YAML (``/**:`` or ``<node_name>:`` with ``ros__parameters``).

    Values under the node's own name override those under ``/**``. Unknown keys are ignored
    (the file may configure other nodes); out-of-range values raise ``ValueError``.
    """
    document = load_yaml(path) or {}
    if not isinstance(document, dict):
        raise ValueError(f'{path}: expected a mapping of node names')
    merged: dict[str, Any] = {}
    for key in ('/**', node_name, '/' + node_name):
        section = document.get(key)
        if isinstance(section, dict):
            params = section.get('ros__parameters', {})
            if not isinstance(params, dict):
                raise ValueError(f'{path}: {key}.ros__parameters must be a mapping')
            merged.update(params)
    return config_from_mapping(merged)


def config_path(*parts: str) -> str:
    """Path of a file under the package's config folder: the installed package's
    share/grasp_vision/config, else the source tree's config/."""
    try:
        from ament_index_python.packages import get_package_share_directory
        return os.path.join(get_package_share_directory('grasp_vision'), 'config', *parts)
    except (ImportError, LookupError, OSError):
        return str(pathlib.Path(__file__).resolve().parents[1].joinpath('config', *parts))
