"""Simulated tactile pads from PyBullet's contact points (#11), ROS-free.

Each pad (:class:`PadSpec`) lies on one link's inner face: a Barrett distal link's side
towards which the finger closes (link +x; the face spans the link's length and width), a
finger unit's tip sphere on its side towards the other unit. Conventions of the reading are
those of :mod:`grasp_executor.tactile`. At every physics step (:meth:`PadSampler.sample`) the
contact points of the pad's link with every other body are summed: querying with the hand as
body A, PyBullet's ``contactNormalOnB`` points from the other body to the hand, so the normal
force on the pad is ``normalForce`` along it; the friction directions it reports do not
follow the argument order but belong to the body of the lower unique id (checked in
test/test_tactile_sim.py), so the friction on the pad is their sum, negated when the hand's
id is the higher. A point counts on the pad when it lies on the face's half of the link
(pad z above ``-depth_m / 2``); its normal force goes to the taxel its projection on the face
falls in (clipped to the grid) as pressure over the taxel's area. A reading averages the
steps since the last one (:meth:`PadSampler.take`). The links carry mass (the URDFs'), so a
pad reads its own fingertip's inertia only through what it touches.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from grasp_executor.hands import BarrettModel, FingerUnitsModel
from grasp_executor.tactile import PadReading, barrett_pad_names, finger_unit_pad_names

ROWS, COLS = 4, 3  # taxels along the finger, across it


@dataclass(frozen=True)
class PadSpec:
    """A pad on ``link`` of ``body`` (-1: its base): its frame's origin (3,) and axes (3, 3;
    columns pad x, y, z) in the link frame, the face's size along pad x and y and the link's
    depth behind it (m)."""

    name: str
    body: int
    link: int
    origin: np.ndarray
    axes: np.ndarray
    length_m: float
    width_m: float
    depth_m: float
    rows: int = ROWS
    cols: int = COLS

    @property
    def taxel_area_m2(self) -> float:
        return self.length_m * self.width_m / (self.rows * self.cols)


def barrett_pads(model: BarrettModel, body: int, joints: dict[str, int]) -> list[PadSpec]:
    """The three distal pads of a hand body (``joints``: joint index by name; a link has its
    joint's index). The distal link runs along its z from 0 to ``model.distal``, its closing
    side is +x: pad x = link z, pad y = -link y, pad z = link x."""
    axes = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
    radius = model.link_width / 2
    names = barrett_pad_names(model.proximal_joints)
    return [PadSpec(names[proximal], body, joints[distal],
                    np.array([radius, 0.0, model.distal / 2]), axes, model.distal,
                    model.link_width, model.link_width)
            for proximal, distal in zip(model.proximal_joints, model.distal_joints,
                                        strict=True)]


def finger_unit_pads(model: FingerUnitsModel, bodies: list[int]) -> list[PadSpec]:
    """One pad per unit on its tip sphere (link 2), facing the other unit along world x: pad
    x = world z (up), pad z = towards the other unit, y completing the frame."""
    homes = np.array(model.homes)
    names = finger_unit_pad_names(len(bodies))
    pads = []
    for index, body in enumerate(bodies):
        inward = 1.0 if homes[index, 0] < homes[1 - index, 0] else -1.0
        z = np.array([inward, 0.0, 0.0])
        x = np.array([0.0, 0.0, 1.0])
        axes = np.column_stack([x, np.cross(z, x), z])
        pads.append(PadSpec(names[index], body, 2, model.tip_radius * z, axes,
                            2 * model.tip_radius, 2 * model.tip_radius, 2 * model.tip_radius))
    return pads


class PadSampler:
    """Sums each pad's contacts at every physics step and averages them into readings."""

    def __init__(self, bullet, client: int, pads: list[PadSpec]) -> None:
        self.bullet, self.client, self.pads = bullet, client, pads
        self._bodies = sorted({pad.body for pad in pads})
        self._sums = [_no_forces(pad) for pad in pads]
        self.steps = 0  # sampled since the last reading
        self._last: list[PadReading] | None = None

    def sample(self) -> None:
        """Add this step's contacts (call after each physics step): one contact query per
        body, and a pad's pose only when its link touches something."""
        points: dict[tuple[int, int], list] = {}
        for body in self._bodies:
            for point in self.bullet.getContactPoints(bodyA=body, physicsClientId=self.client):
                points.setdefault((body, point[3]), []).append(point)
        for pad, total in zip(self.pads, self._sums, strict=True):
            touching = points.get((pad.body, pad.link))
            if touching:
                for key, value in pad_forces(self.bullet, self.client, pad, touching).items():
                    total[key] = total[key] + value
        self.steps += 1

    def take(self, stamp_s: float) -> list[PadReading]:
        """The readings averaged over the steps since the last call (the last call's again
        when no step was sampled since; all zero before any)."""
        if self.steps == 0 and self._last is not None:
            return self._last
        steps = max(self.steps, 1)
        readings = []
        for pad, total in zip(self.pads, self._sums, strict=True):
            normal = total['normal'] / steps
            contact = total['weighted'] / total['normal'] if total['normal'] > 0 else np.zeros(3)
            readings.append(PadReading(
                pad.name, pad.name, total['pressures'] / steps, contact, float(normal),
                total['shear'] / steps, bool(normal > 0.0), stamp_s))
        self._sums = [_no_forces(pad) for pad in self.pads]
        self.steps = 0
        self._last = readings
        return readings


def _no_forces(pad: PadSpec) -> dict:
    """:func:`pad_forces` of a pad touching nothing."""
    return {'pressures': np.zeros((pad.rows, pad.cols)), 'weighted': np.zeros(3),
            'normal': 0.0, 'shear': np.zeros(3)}


def pad_forces(bullet, client: int, pad: PadSpec, points=None) -> dict:
    """This step's pressures (rows, cols; Pa), normal force (N), shear (3,; N, pad frame) and
    normal-force-weighted contact position (3,; pad frame, on the face) of one pad, from
    ``points`` (its link's contact points, the hand's body as A; queried when None)."""
    if points is None:
        points = bullet.getContactPoints(bodyA=pad.body, linkIndexA=pad.link,
                                         physicsClientId=client)
    points = [p for p in points if p[2] != pad.body and p[9] > 0.0]
    if not points:
        return _no_forces(pad)
    if pad.link < 0:  # the body's base
        position, orientation = bullet.getBasePositionAndOrientation(pad.body,
                                                                     physicsClientId=client)
    else:
        position, orientation = bullet.getLinkState(pad.body, pad.link,
                                                    computeForwardKinematics=True,
                                                    physicsClientId=client)[4:6]
    rotation = np.array(bullet.getMatrixFromQuaternion(orientation)).reshape(3, 3)
    to_pad = (rotation @ pad.axes).T  # world -> pad axes
    centre = np.array(position) + rotation @ pad.origin
    forces = np.array([p[9] for p in points])
    local = (np.array([p[5] for p in points]) - centre) @ to_pad.T
    signs = np.array([-1.0 if pad.body > p[2] else 1.0 for p in points])
    friction = signs[:, None] * (np.array([p[10] for p in points])[:, None]
                                 * np.array([p[11] for p in points])
                                 + np.array([p[12] for p in points])[:, None]
                                 * np.array([p[13] for p in points]))
    front = local[:, 2] >= -pad.depth_m / 2  # the rest is on the back of the link
    forces, local, friction = forces[front], local[front], friction[front]
    shear = (friction @ to_pad.T).sum(axis=0)
    normal = float(forces.sum())
    weighted = np.array([forces @ local[:, 0], forces @ local[:, 1], 0.0])
    rows = np.clip(((local[:, 0] / pad.length_m + 0.5) * pad.rows).astype(int), 0, pad.rows - 1)
    cols = np.clip(((local[:, 1] / pad.width_m + 0.5) * pad.cols).astype(int), 0, pad.cols - 1)
    pressures = np.zeros((pad.rows, pad.cols))
    np.add.at(pressures, (rows, cols), forces / pad.taxel_area_m2)
    return {'pressures': pressures, 'weighted': weighted, 'normal': normal, 'shear': shear}
