"""``detect_image``: the detector core on image files, no ROS graph needed (SPEC 5).

    detect_image [--camera-info CAMERA.yaml] [--params-file PARAMS.yaml] [--json]
                 [--debug-dir DIR] IMAGE...
    detect_image --demo [--out DIR]

With ``--json`` one candidates document per image is printed, one per line, in input order;
an image that cannot be processed gives ``{"schema": ..., "image": ..., "error": "..."}`` in
its place and the exit status is 1. Without ``--json`` a short summary per image is printed.
``--demo`` renders the built-in sample scene, runs the detector on it and writes the scene,
the annotated image, the JSON document and the camera/parameter files to ``--out``.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence

import cv2
import numpy as np

from grasp_vision import detector, drawing, groundtruth, synthetic
from grasp_vision.camera import PinholeCamera, load_camera_yaml, write_camera_yaml
from grasp_vision.candidates import SCHEMA
from grasp_vision.config import DetectorConfig, load_params_file

DEFAULT_FOCAL_PX = 600.0


def read_image(path: str) -> np.ndarray:
    """An image file as (H, W) grey or (H, W, 3) RGB, uint8 or uint16.

    The EXIF orientation of photographs is applied; an alpha channel is dropped.
    """
    image = cv2.imread(path, cv2.IMREAD_ANYDEPTH | cv2.IMREAD_ANYCOLOR)
    if image is None:
        raise ValueError(f'cannot read image {path!r}')
    if image.ndim == 3:
        return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
    return image


def write_rgb(path: str, image: np.ndarray) -> None:
    if not cv2.imwrite(path, cv2.cvtColor(image, cv2.COLOR_RGB2BGR)):
        raise OSError(f'cannot write {path!r}')


class CameraSource:
    """The camera for each image: from a calibration file, or a default with a warning."""

    def __init__(self, path: str | None) -> None:
        self.calibrated = None
        if path:
            self.calibrated = load_camera_yaml(path)
        self.warned = False

    def for_image(self, width: int, height: int) -> PinholeCamera:
        if self.calibrated is None:
            if not self.warned:
                print(f'detect_image: no --camera-info, assuming fx = fy = {DEFAULT_FOCAL_PX} px'
                      ' and the principal point at the image centre', file=sys.stderr)
                self.warned = True
            return PinholeCamera.default_for(width, height, DEFAULT_FOCAL_PX)
        camera, cal_width, cal_height = self.calibrated
        if cal_width and cal_height and (cal_width, cal_height) != (width, height):
            raise ValueError(f'camera info is for {cal_width}x{cal_height} images, '
                             f'this image is {width}x{height}')
        return camera


def _summary_line(path: str, detection: detector.Detection) -> str:
    kinds = {}
    for grasp in detection.grasps:
        kinds[grasp.kind] = kinds.get(grasp.kind, 0) + 1
    best = detection.grasps[0] if detection.grasps else None
    best_text = (f'best: {best.kind} on object {best.object_id}, mu_min {best.mu_min:.3f}, '
                 f'score {best.score:.3f}' if best else 'no grasp')
    return (f'{path}: {len(detection.objects)} objects, {len(detection.grasps)} grasps '
            f'{kinds}; {best_text}; {detection.timing_ms["total"]:.1f} ms')


def process(paths: Sequence[str], config: DetectorConfig, cameras: CameraSource,
            as_json: bool, debug_dir: str | None) -> int:
    """Run the detector on each image and print; returns the exit status."""
    status = 0
    for path in paths:
        try:
            image = read_image(path)
            height, width = image.shape[:2]
            result = detector.detect(image, cameras.for_image(width, height), config)
        except (ValueError, OSError) as error:
            status = 1
            if as_json:
                print(json.dumps({'schema': SCHEMA, 'image': path,
                                  'error': str(error)}), flush=True)
            else:
                print(f'{path}: error: {error}', file=sys.stderr)
            continue
        if debug_dir:
            name = os.path.splitext(os.path.basename(path))[0] + '_annotated.png'
            write_rgb(os.path.join(debug_dir, name), drawing.annotate(image, result))
        if as_json:
            print(json.dumps(result.to_document(path)), flush=True)
        else:
            print(_summary_line(path, result), flush=True)
    return status


def run_demo(out_dir: str, config: DetectorConfig) -> int:
    """Detect on the built-in scene, write the results to ``out_dir`` and print a summary."""
    os.makedirs(out_dir, exist_ok=True)
    image, shapes = synthetic.demo_scene()
    height, width = image.shape[:2]
    camera = PinholeCamera.default_for(width, height, DEFAULT_FOCAL_PX)
    scene_path = os.path.join(out_dir, 'demo_scene.png')
    write_rgb(scene_path, image)
    write_camera_yaml(os.path.join(out_dir, 'demo_camera.yaml'), camera, width, height)
    result = detector.detect(image, camera, config)
    document = result.to_document(scene_path)
    with open(os.path.join(out_dir, 'demo_candidates.json'), 'w', encoding='utf-8') as stream:
        json.dump(document, stream, indent=1)
    write_rgb(os.path.join(out_dir, 'demo_annotated.png'), drawing.annotate(image, result))
    boundary = groundtruth.Boundary.of(shapes)
    metres_per_px = camera.metres_per_pixel(config.object_plane_depth_m)
    valid = sum(not groundtruth.grasp_problems(g, boundary, config.friction_coefficient,
                                               config.finger_width_m / metres_per_px)
                for g in document['grasps'])
    print(_summary_line(scene_path, result))
    for obj in result.objects:
        grasps = [g for g in result.grasps if g.object_id == obj.object_id]
        kinds = sorted({g.kind for g in grasps})
        print(f'  object {obj.object_id}: {len(obj.contours)} contours, {len(obj.regions)} '
              f'grasp regions, {len(grasps)} grasps ({", ".join(kinds) or "none"})')
    print(f'  {valid}/{len(document["grasps"])} grasps valid against the true outlines')
    print(f'  wrote {out_dir}/demo_scene.png, demo_annotated.png, demo_candidates.json, '
          'demo_camera.yaml')
    return 0 if valid == len(document['grasps']) and valid > 0 else 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='detect_image', description='Robust three-finger grasps on planar objects in '
        'image files (the grasp_vision detector core, no ROS graph).')
    parser.add_argument('images', nargs='*', metavar='IMAGE')
    parser.add_argument('--camera-info', metavar='CAMERA.yaml',
                        help='ROS camera calibration YAML (default: fx = fy = 600 px, centred)')
    parser.add_argument('--params-file', metavar='PARAMS.yaml',
                        help='ROS 2 parameter YAML of the detector node (/** or detector:)')
    parser.add_argument('--json', action='store_true',
                        help='print one JSON candidates document per image')
    parser.add_argument('--debug-dir', metavar='DIR', help='write annotated images here')
    parser.add_argument('--demo', action='store_true', help='run on the built-in scene')
    parser.add_argument('--out', default='out', help='output folder of --demo')
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    arguments = build_parser().parse_args(argv)
    try:
        config = (load_params_file(arguments.params_file) if arguments.params_file
                  else DetectorConfig())
        if arguments.demo:
            return run_demo(arguments.out, config)
        if not arguments.images:
            build_parser().error('no IMAGE given (or use --demo)')
        cameras = CameraSource(arguments.camera_info)
    except (ValueError, OSError) as error:
        print(f'detect_image: {error}', file=sys.stderr)
        return 2
    if arguments.debug_dir:
        os.makedirs(arguments.debug_dir, exist_ok=True)
    return process(arguments.images, config, cameras, arguments.json, arguments.debug_dir)


if __name__ == '__main__':
    sys.exit(main())
