"""Segmentation: hysteresis, the local table brightness, touching neighbours, photographs."""
import pathlib

import cv2
import numpy as np

from grasp_vision import cli, contours, detector, groundtruth, segmentation, synthetic
from grasp_vision.camera import PinholeCamera
from grasp_vision.config import DetectorConfig
from sim_bridge import population

DATA = pathlib.Path(__file__).resolve().parent / 'data'


def disk(mask_shape, centre, radius):
    vv, uu = np.mgrid[0:mask_shape[0], 0:mask_shape[1]]
    return (uu - centre[0]) ** 2 + (vv - centre[1]) ** 2 <= radius ** 2


def test_hysteresis_keeps_an_objects_dim_part_and_drops_unseeded_and_specks():
    distance = np.zeros((60, 120), np.float32)
    distance[10:50, 10:40] = 1.0 ** 2  # strong
    distance[10:50, 40:55] = 0.35 ** 2  # dim part of the same object (relief)
    distance[10:50, 80:110] = 0.35 ** 2  # dim region with no strong pixel: table
    distance[5:7, 40:42] = 0.35 ** 2  # a 2 x 2 speck of texture touching nothing
    distance[28:30, 8:10] = 0.35 ** 2  # a speck beside the object: opened away
    mask = segmentation.hysteresis(distance, 0.6, 0.3)
    assert mask[12:48, 12:53].all()
    assert not mask[:, 70:].any() and not mask[5:7, 40:42].any()
    assert not mask[28:30, 8].any()
    # without a lower threshold, the dim part is lost
    assert not segmentation.hysteresis(distance, 0.6, 0.6)[20:40, 45:52].any()
    # a dim region as large as an object is one (a dim coin), a smaller one is not
    assert segmentation.hysteresis(distance, 0.6, 0.3, min_area_px=1000)[15:45, 85:105].all()
    assert not segmentation.hysteresis(distance, 0.6, 0.3, min_area_px=1300)[:, 70:].any()


def test_local_brightness_follows_uneven_light_and_not_the_objects():
    height, width = 240, 320
    vv, uu = np.mgrid[0:height, 0:width].astype(np.float32)
    light = -0.7 * np.exp(-(((uu - 230) ** 2 + (vv - 170) ** 2) / (2 * 60.0 ** 2)))
    log_ratio = np.repeat(light[..., None], 3, axis=2)
    objects = disk((height, width), (80, 80), 30) | disk((height, width), (230, 170), 28)
    log_ratio[objects] += 1.0
    correction = segmentation.local_brightness(log_ratio, 0.2, 0.3, 12)
    table = ~(cv2.dilate(objects.astype(np.uint8), np.ones((9, 9), np.uint8)) > 0)
    error = np.abs(correction - light)[table]
    assert np.percentile(error, 99) < 0.1 and error.max() < 0.2
    corrected = log_ratio[..., 0] - correction
    assert np.median(corrected[objects]) > 0.85  # an object is not taken for light
    # the quadratic alone leaves the dark pool as material: 0.7 is beyond the shadow limit
    assert segmentation.object_distance(log_ratio, 0.3)[table].max() > 0.2 ** 2
    assert segmentation.object_distance(corrected[..., None].repeat(3, 2), 0.3)[
        table].max() < 0.2 ** 2  # below the contrast threshold: table


def seam_scene(seam_value):
    """Two disks joined by a 3 px bridge whose distance is ``seam_value`` (squared: 1 inside)."""
    mask = np.zeros((80, 160), np.uint8)
    mask[disk(mask.shape, (45, 40), 30)] = 1
    mask[disk(mask.shape, (112, 40), 30)] = 1
    distance = mask.astype(np.float32)
    mask[39:42, 74:83] = 1
    distance[39:42, 74:83] = seam_value
    return mask, distance


def test_touching_objects_are_cut_at_a_dim_seam_only():
    mask, distance = seam_scene(0.3 ** 2)
    cut = segmentation.split_touching(mask, distance, 100)
    assert cv2.connectedComponents(cut, connectivity=8)[0] - 1 == 2
    assert (mask.astype(bool) & ~cut.astype(bool)).sum() < 20  # a thin cut, nothing else
    mask, distance = seam_scene(1.0)  # one material: a dumbbell, not two objects
    assert np.array_equal(segmentation.split_touching(mask, distance, 100), mask)


def test_specks_are_left_alone_and_a_chain_of_three_is_cut_round_by_round():
    """A table's texture leaves hundreds of specks in a mask (720 on a stereo pair): they are
    kept as they are, and two touching objects among them are still cut apart; three in a
    row, joined by two dim seams, end in three parts."""
    mask, distance = seam_scene(0.3 ** 2)
    specks = np.zeros_like(mask, bool)
    specks[::4, ::4] = True
    specks &= cv2.dilate(mask, np.ones((5, 5), np.uint8)) == 0
    speckled = mask | specks.astype(np.uint8)
    cut = segmentation.split_touching(speckled, distance, 100)
    assert specks.sum() > 300 and cut[specks].all()
    assert cv2.connectedComponents(cut, connectivity=8)[0] - 1 == 2 + specks.sum()
    chain = np.zeros((80, 230), np.uint8)
    for centre in (40, 107, 174):
        chain[disk(chain.shape, (centre, 40), 30)] = 1
    distance = chain.astype(np.float32)
    for left in (69, 136):
        chain[39:42, left:left + 9] = 1
        distance[39:42, left:left + 9] = 0.3 ** 2
    cut = segmentation.split_touching(chain, distance, 100)
    assert cv2.connectedComponents(cut, connectivity=8)[0] - 1 == 3


def test_a_region_with_one_deepest_plateau_has_no_waist_and_growth_ties_take_the_larger():
    """A disk (one plateau of local maxima) is never cut, whatever its seam; in a 1 x 7
    strip grown from labels 1 and 2 at its ends the middle pixel is reached by both at
    step 3 and takes 2."""
    crop = np.zeros((70, 70), np.uint8)
    crop[disk(crop.shape, (35, 35), 30)] = 1
    depth = cv2.distanceTransform(crop, cv2.DIST_L2, 5)
    assert segmentation._waist_cut(crop, depth, np.zeros_like(depth)) is None
    markers = np.array([[0, 1, 0, 0, 0, 0, 0, 2, 0]], np.int32)
    strip = np.array([[0, 1, 1, 1, 1, 1, 1, 1, 0]], np.uint8)
    grown = segmentation._geodesic_labels(markers, strip, 10)
    assert grown.tolist() == [[0, 1, 1, 1, 2, 2, 2, 2, 0]]


def test_no_population_object_is_split_or_merged():
    """Every family of the closed loop's population, drawn 1 mm/px: one object each."""
    documents = population.population('dev', 3, seed=2)
    rng = np.random.default_rng(0)
    for document in documents:
        offset = np.array([320.0, 240.0])
        shape = synthetic.Shape(document['name'], np.array(document['outer']) * 1000 + offset,
                                [np.array(h) * 1000 + offset for h in document['holes']])
        image = synthetic.render([shape], look=synthetic.random_appearance(rng),
                                 seed=int(rng.integers(1000)))
        for cells in (0, 12):
            seg = segmentation.segment(image, 0.2, 0.3, 400, cells)
            assert seg.count == 1, (document['name'], cells)


def test_contour_refinement_takes_the_outermost_edge():
    """Dark relief 2 px inside the edge of a bright square: the contour stays on the edge."""
    image = np.full((120, 120, 3), 60, np.uint8)
    image[30:90, 30:90] = 200
    image[30:90, 33:36] = 60  # a dark line of relief parallel to the left edge
    seg = segmentation.segment(image, 0.2, 0.3, 400)
    (outer,) = contours.object_contours(seg, 0, 3.0, 400)
    left = outer.points[np.abs(outer.points[:, 1] - 60) < 15]
    left = left[left[:, 0] < 60]
    assert np.abs(left[:, 0] - 29.5).max() < 0.6


def coins():
    return (cli.read_image(str(DATA / 'coins.png')),
            groundtruth.load_outlines(str(DATA / 'coins_truth.json')))


def judge(document, shapes, finger_px, mu=0.4, max_distance_px=2.0):
    """(grasps on a true outline, valid grasps, objects with a valid grasp)."""
    tally = groundtruth.tally_objects(document, shapes, mu, finger_px, max_distance_px)
    return tally.on_one_outline, tally.valid, tally.objects_held


def test_real_photograph_of_coins_with_the_local_table_model():
    """skimage's coins (24 on cloth, uneven light): traced outlines, not the detector's."""
    image, shapes = coins()
    config = DetectorConfig(background_mesh_cells=12)
    camera = PinholeCamera.default_for(image.shape[1], image.shape[0])
    document = detector.detect(image, camera, config).to_document()
    finger_px = config.finger_width_m / camera.metres_per_pixel(config.object_plane_depth_m)
    on_outline, valid, held = judge(document, shapes, finger_px)
    grasps = len(document['grasps'])
    assert grasps >= 60 and on_outline / grasps >= 0.95 and valid / grasps >= 0.95
    assert held >= 22
    # the quadratic table model alone merges neighbours through the darker cloth
    plain = detector.detect(image, camera, DetectorConfig()).to_document()
    assert judge(plain, shapes, finger_px)[2] < held


def test_photograph_like_renders_of_24_small_objects():
    """Relief, highlights, vignetting, uneven light and touching neighbours (exact truth)."""
    rng = np.random.default_rng(101)
    config = DetectorConfig(background_mesh_cells=12)
    camera = PinholeCamera.default_for(640, 480)
    finger_px = config.finger_width_m / camera.metres_per_pixel(config.object_plane_depth_m)
    grasps = on_outline = valid = held = objects = 0
    for _ in range(3):
        image, shapes = synthetic.tabletop_photo(rng)
        document = detector.detect(image, camera, config).to_document()
        counts = judge(document, shapes, finger_px)
        grasps += len(document['grasps'])
        on_outline, valid, held = (a + b for a, b in zip((on_outline, valid, held), counts,
                                                         strict=True))
        objects += len(shapes)
    assert on_outline / grasps >= 0.9 and valid / grasps >= 0.85
    assert held >= 0.75 * objects


def test_a_masks_cover_on_the_working_grid_is_the_whole_frames_over_its_window():
    """``_cover`` resizes only the window holding the mask: the same shares as resizing
    the whole frame (area averaging by 2), and the whole frame when the sizes do not divide."""
    rng = np.random.default_rng(8)
    for _ in range(40):
        mask = np.zeros((480, 640), bool)
        top, left = rng.integers(0, 470), rng.integers(0, 630)
        mask[top:top + rng.integers(1, 150), left:left + rng.integers(1, 150)] = True
        mask &= rng.random(mask.shape) < 0.8
        whole = cv2.resize(mask.astype(np.float32), (320, 240), interpolation=cv2.INTER_AREA)
        window, cover = segmentation._cover(mask, (240, 320))
        placed = np.zeros_like(whole)
        placed[window] = cover
        assert np.array_equal(placed, whole)
    odd = np.zeros((481, 641), bool)
    odd[100:120, 200:230] = True
    window, cover = segmentation._cover(odd, (240, 320))
    assert cover.shape == (240, 320) and window == (slice(0, 240), slice(0, 320))
