"""Textured PyBullet scenes seen by a stereo pair, with their truth, for the stereo tests."""
import numpy as np

from grasp_vision import stereo
from sim_bridge import bodies, objects, world

BASELINE_M = 0.06
PLATE = {'name': 'plate', 'thickness_m': 0.022, 'pose': [0.01, -0.01, 0.4],
         'outer': [[-0.04, -0.025], [0.04, -0.025], [0.045, 0.02], [-0.035, 0.03]]}


def projections(camera: world.Camera) -> tuple[np.ndarray, np.ndarray]:
    """The left and right 3x4 projection matrices of :func:`sim_bridge.world.stereo_pair`'s
    cameras as camera_info gives them (the right P[0, 3] = -fx * B)."""
    left = np.hstack([camera.k, np.zeros((3, 1))])
    right = left.copy()
    right[0, 3] = -camera.k[0, 0] * BASELINE_M
    return left, right


def render(documents, table_m, tilt, azimuth, seed=1, textures=True):
    """The scene's pair (RGB), its rig, the left camera, and per body the world outline
    rings (outer first) of its top face."""
    sim = world.SimWorld()
    sim.reset(texture_seed=seed if textures else None, table_height_m=table_m)
    placed = []
    for document in documents:
        spec = objects.spec_from_document(document)
        placed.append((sim.add_object(spec), spec))
    sim.step(0.3)
    camera = world.tilted_camera(tilt, azimuth, 0.6, (0.0, 0.0, table_m))
    left_camera, right_camera = world.stereo_pair(camera, BASELINE_M)
    left, _ = sim.render(left_camera)
    right, _ = sim.render(right_camera)
    rig = stereo.StereoRig.from_projections(*projections(left_camera))
    tops = []
    for body, spec in placed:
        position, orientation = bodies.body_pose(sim.bullet, sim.client, body)
        rotation = np.array(sim.bullet.getMatrixFromQuaternion(orientation)).reshape(3, 3)
        rings = []
        for ring in (spec.outer, *spec.holes):
            ring = ring - spec.mass_properties().centroid
            corners = np.column_stack([ring, np.full(len(ring), spec.thickness_m / 2)])
            rings.append(corners @ rotation.T + position)
        tops.append(rings)
    sim.close()
    return left, right, rig, left_camera, tops
