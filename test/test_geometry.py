"""Pixels to the table plane through the camera pose, against the simulator's cameras."""
import numpy as np
import pytest

from grasp_executor import geometry
from sim_bridge import world


@pytest.mark.parametrize('camera', [world.overhead_camera(), world.side_camera(height_m=0.3)])
def test_projected_points_come_back_to_the_plane(camera):
    rng = np.random.default_rng(1)
    points = np.column_stack([rng.uniform(-0.1, 0.1, 8), rng.uniform(-0.05, 0.2, 8),
                              np.full(8, 0.01)])
    pixels = camera.project(points)
    back = geometry.pixels_to_plane(pixels, camera.k, np.array(camera.position),
                                    camera.optical_rotation(), 0.01)
    np.testing.assert_allclose(back, points, atol=1e-9)


def test_image_directions_map_to_world_directions():
    camera = world.overhead_camera()
    origin = np.array([[0.02, 0.03, 0.0]])
    for angle in (0.0, 0.7, 2.5):
        world_direction = np.array([np.cos(angle), np.sin(angle)])
        ahead = origin + np.append(world_direction, 0.0) * 0.01
        u0, u1 = camera.project(origin)[0], camera.project(ahead)[0]
        image_direction = (u1 - u0) / np.linalg.norm(u1 - u0)
        mapped = geometry.directions_to_plane(u0[None], image_direction[None], camera.k,
                                              np.array(camera.position),
                                              camera.optical_rotation(), 0.0)[0]
        np.testing.assert_allclose(mapped, world_direction, atol=1e-6)


def test_rays_that_miss_the_plane_are_refused():
    camera = world.side_camera(height_m=0.3)
    with pytest.raises(ValueError, match='plane'):
        geometry.pixels_to_plane(np.array([[320.0, 10.0]]), camera.k, np.array(camera.position),
                                 camera.optical_rotation(), 0.0)
