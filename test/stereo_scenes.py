"""Textured PyBullet scenes seen by a stereo pair, with their truth, for the stereo tests."""
import numpy as np

from grasp_vision import stereo
from sim_bridge import bodies, objects, world

BASELINE_M = 0.06
PLATE = {'name': 'plate', 'thickness_m': 0.022, 'pose': [0.01, -0.01, 0.4],
         'outer': [[-0.04, -0.025], [0.04, -0.025], [0.045, 0.02], [-0.035, 0.03]]}


def projections(camera: world.Camera) -> tuple[np.ndarray, np.ndarray]:
    """The pair's projection matrices as camera_info gives them."""
    return world.stereo_projections(camera, BASELINE_M)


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
    tops = [bodies.cap_outline(sim.bullet, sim.client, body, spec) for body, spec in placed]
    sim.close()
    return left, right, rig, left_camera, tops
