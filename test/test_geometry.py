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


def test_a_side_silhouette_goes_to_its_measured_front_face():
    """A triangle standing with its front face at world y = -0.012, seen by the side camera
    (0.6 m away along +y, 5 cm up): with the stereo depth of that face at one pixel the
    outline lands on the plane y = -0.012 (the optical axis is horizontal, so the face's
    depth there is 0.588 m times the ray's length along the axis, 1); from the grazing rays
    of its lowest pixels alone, on the plane through its base, the same here."""
    camera = world.side_camera()
    outline = np.array([[-0.04, -0.012, 0.0], [0.04, -0.012, 0.0], [0.0, -0.012, 0.07]])
    pixels = camera.project(outline)
    position, rotation = np.array(camera.position), camera.optical_rotation()
    centre = pixels.mean(axis=0)
    points, depth = geometry.silhouette_to_plane(pixels, camera.k, position, rotation,
                                                 face=(centre, 0.588))
    np.testing.assert_allclose(points, outline, atol=1e-9)
    assert depth == pytest.approx(0.588)
    grazing, _ = geometry.silhouette_to_plane(pixels, camera.k, position, rotation,
                                              lowest_px=2)
    np.testing.assert_allclose(grazing, outline, atol=1e-6)
    farther, depth = geometry.silhouette_to_plane(pixels, camera.k, position, rotation,
                                                  face=(centre, 0.6))
    assert depth == pytest.approx(0.6) and np.allclose(farther[:, 1], 0.0)
