"""Detector core speed, side by side with earlier code and a naive exhaustive baseline.

    .venv/bin/python bench/detector_bench.py [--scenes 40] [--repeats 3] [--baseline 3]
                                             [--crowded 3] [--before DIR ...]
                                             [--plain-process]

Two sets of frames: ``--scenes`` synthetic 640x480 scenes of one or two objects
(:func:`grasp_vision.synthetic.random_scene`, seed ``--seed``), and crowded frames of many
small objects: the real photograph ``test/data/coins.png`` (24 coins, 384x303) and
``--crowded`` renders of 24 (:func:`grasp_vision.synthetic.tabletop_photo`).

Each code version (this checkout and, with ``--before DIR ...``, earlier ones) runs in its
own worker process on the same frames. The runs are interleaved: every frame is timed
``--repeats`` times per version, the versions alternating, and the least of its repeats is
kept (the machine's load only ever adds time). Printed per version: ``timing_ms.total``
median and 95th percentile over the scenes, and on the crowded frames the time per detected
object (median over frames; default parameters for every version, and this checkout's with
``background_mesh_cells: 12`` beside). The baseline takes the contour points inside the
grasp regions every ``BASELINE_SPACING_PX`` and tests every triplet of them one by one with
the exact wrench test (no regions, culling or vectorisation); it runs on the first
``--baseline`` scenes, and the ratio is taken on them. Each earlier version's documents are
compared with this checkout's (default parameters). Results go to
``out/detector_bench.json``.

Each worker first sets up its process as that version's detector node does: the allocator
(:func:`grasp_vision.allocator.keep_heap_pages`: a frame's temporaries stay in the heap
instead of being given back and faulted in again, about 900 page faults a frame) and, in
versions that have it, one BLAS thread (:func:`grasp_vision.threads.single_threaded_blas`);
``--plain-process`` leaves glibc's adaptive settings and OpenBLAS's threads, as a plain
Python process has them.
"""
from __future__ import annotations

import argparse
import itertools
import json
import os
import statistics
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BASELINE_SPACING_PX = 12
PHOTO_PARAMETERS = {'background_mesh_cells': 12}


def naive_exhaustive(result, mu: float) -> tuple[int, int]:
    """Test every triplet of region points of every object one at a time: (tested, passed)."""
    from grasp_vision import force_closure
    tested = passed = 0
    for obj in result.objects:
        points, normals = [], []
        for region in obj.regions:
            contour = obj.contours[region.contour]
            index = (region.start + np.arange(0, region.length, BASELINE_SPACING_PX)) % len(
                contour.points)
            points.extend(contour.points[index])
            normals.extend(contour.normals[index])
        for a, b, c in itertools.combinations(range(len(points)), 3):
            tested += 1
            contacts = np.array([points[a], points[b], points[c]])
            directions = np.array([normals[a], normals[b], normals[c]])
            passed += bool(force_closure.is_force_closure(contacts, directions, mu))
    return tested, passed


def as_the_node(root: str = HERE) -> None:
    """Set up this process as the detector node of the version at ``root`` does (module
    docstring; the other benches of the detector use it too)."""
    from grasp_vision.allocator import keep_heap_pages
    keep_heap_pages()
    if os.path.exists(os.path.join(root, 'grasp_vision', 'threads.py')):
        from grasp_vision.threads import single_threaded_blas
        single_threaded_blas()


def worker(frames_path: str, node_settings: bool) -> None:
    """Serve timing requests on stdin: ``index repeats parameters-json`` -> one JSON line."""
    if node_settings:
        as_the_node(os.getcwd())
    from grasp_vision import detector
    from grasp_vision.camera import PinholeCamera
    from grasp_vision.config import DetectorConfig
    frames = np.load(frames_path)
    images = [frames[f'frame{k}'] for k in range(len(frames.files))]
    detector.detect(images[0], PinholeCamera.default_for(640, 480), DetectorConfig())  # warm
    for line in sys.stdin:
        index, repeats, parameters = line.split(' ', 2)
        image = images[int(index)]
        camera = PinholeCamera.default_for(image.shape[1], image.shape[0])
        config = DetectorConfig(**json.loads(parameters))
        best = np.inf
        for _ in range(int(repeats)):
            result = detector.detect(image, camera, config)
            best = min(best, result.timing_ms['total'])
        document = result.to_document()
        document.pop('timing_ms')
        print(json.dumps({'ms': best, 'objects': len(result.objects),
                          'document': json.dumps(document, sort_keys=True)}), flush=True)


class Worker:
    def __init__(self, root: str, frames_path: str, node_settings: bool) -> None:
        environment = dict(os.environ, PYTHONPATH=root)
        self.process = subprocess.Popen(
            [sys.executable, os.path.abspath(__file__), '--worker', frames_path]
            + ([] if node_settings else ['--plain-process']),
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=environment,
            cwd=root)

    def time(self, index: int, repeats: int, parameters: dict) -> dict:
        self.process.stdin.write(f'{index} {repeats} {json.dumps(parameters)}\n')
        self.process.stdin.flush()
        line = self.process.stdout.readline()
        if not line:
            raise RuntimeError('a bench worker ended early')
        return json.loads(line)

    def close(self) -> None:
        self.process.stdin.close()
        self.process.wait(timeout=60)


def frames(arguments) -> tuple[list[np.ndarray], int]:
    from grasp_vision import cli, synthetic
    rng = np.random.default_rng(arguments.seed)
    scenes = [synthetic.random_scene(rng)[0] for _ in range(arguments.scenes)]
    crowded = [cli.read_image(os.path.join(HERE, 'test', 'data', 'coins.png'))]
    rng = np.random.default_rng(arguments.seed + 1)
    crowded += [synthetic.tabletop_photo(rng)[0] for _ in range(arguments.crowded)]
    return scenes + crowded, len(scenes)


def timed(workers: dict[str, Worker], jobs: list[tuple[str, int, dict]], repeats: int
          ) -> dict[tuple[str, int, str], dict]:
    """Every (version, frame, parameters) job, ``repeats`` rounds, versions alternating."""
    best: dict[tuple[str, int, str], dict] = {}
    for _ in range(repeats):
        for label, index, parameters in jobs:
            key = (label, index, json.dumps(parameters, sort_keys=True))
            answer = workers[label].time(index, 1, parameters)
            if key not in best or answer['ms'] < best[key]['ms']:
                best[key] = answer
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--scenes', type=int, default=40)
    parser.add_argument('--crowded', type=int, default=3)
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--baseline', type=int, default=3)
    parser.add_argument('--seed', type=int, default=2024)
    parser.add_argument('--before', nargs='+', default=[],
                        help='checkouts of earlier code to time beside')
    parser.add_argument('--plain-process', action='store_true',
                        help="glibc's adaptive allocator and OpenBLAS's threads, not the "
                             "detector node's settings")
    parser.add_argument('--worker', help=argparse.SUPPRESS)
    arguments = parser.parse_args()
    if arguments.worker:
        worker(arguments.worker, not arguments.plain_process)
        return
    if arguments.baseline < 1:
        parser.error('--baseline needs at least one scene (the speed-up is taken on them)')
    if not arguments.plain_process:  # the baseline in this process, as the workers
        as_the_node(HERE)
    images, count = frames(arguments)
    os.makedirs('out', exist_ok=True)
    frames_path = os.path.abspath(os.path.join('out', 'detector_bench_frames.npz'))
    np.savez(frames_path, **{f'frame{k}': image for k, image in enumerate(images)})
    versions = {'this checkout': HERE}
    for before in arguments.before:
        versions[f'before ({os.path.basename(before.rstrip("/"))})'] = os.path.abspath(before)
    workers = {label: Worker(root, frames_path, not arguments.plain_process)
               for label, root in versions.items()}
    jobs = [(label, index, {}) for index in range(len(images)) for label in versions]
    jobs += [('this checkout', index, PHOTO_PARAMETERS) for index in range(count, len(images))]
    try:
        best = timed(workers, jobs, arguments.repeats)
    finally:
        for running in workers.values():
            running.close()
    process = ('a plain process' if arguments.plain_process
               else "each version's node's process settings")
    summary = {'scenes': count, 'crowded_frames': len(images) - count,
               'repeats': arguments.repeats, 'process': process, 'versions': {}}
    print(f'detector core, least of {arguments.repeats} interleaved runs per frame, '
          f'{process}')
    reference = None
    for label in versions:
        one = [best[(label, k, '{}')]['ms'] for k in range(count)]
        crowded = [best[(label, k, '{}')] for k in range(count, len(images))]
        per_object = [c['ms'] / max(c['objects'], 1) for c in crowded]
        row = {'median_ms': statistics.median(one), 'p95_ms': float(np.percentile(one, 95)),
               'crowded_ms_per_object': statistics.median(per_object),
               'crowded_objects': [c['objects'] for c in crowded]}
        documents = [best[(label, k, '{}')]['document'] for k in range(len(images))]
        if reference is None:
            reference = documents
        else:
            row['same_documents'] = sum(a == b for a, b in zip(reference, documents,
                                                                 strict=True))
        summary['versions'][label] = row
        same = (f'; same documents on {row["same_documents"]}/{len(images)} frames'
                if 'same_documents' in row else '')
        print(f'  {label:28s} {count} scenes: median {row["median_ms"]:6.1f} ms, p95 '
              f'{row["p95_ms"]:6.1f} ms; crowded frames ({row["crowded_objects"]} objects): '
              f'{row["crowded_ms_per_object"]:5.2f} ms per object{same}')
    photo = [best[('this checkout', k, json.dumps(PHOTO_PARAMETERS, sort_keys=True))]
             for k in range(count, len(images))]
    summary['photo_ms_per_object'] = statistics.median(c['ms'] / max(c['objects'], 1)
                                                       for c in photo)
    print(f'  {"this checkout, mesh cells 12":28s} crowded frames '
          f'({[c["objects"] for c in photo]} objects): '
          f'{summary["photo_ms_per_object"]:5.2f} ms per object')
    from grasp_vision import detector
    from grasp_vision.camera import PinholeCamera
    from grasp_vision.config import DetectorConfig
    config = DetectorConfig()
    camera = PinholeCamera.default_for(640, 480)
    baseline_ms, tested = [], 0
    for image in images[:arguments.baseline]:
        result = detector.detect(image, camera, config)
        started = time.perf_counter()
        tested += naive_exhaustive(result, config.friction_coefficient)[0]
        baseline_ms.append((time.perf_counter() - started) * 1e3)
    core = [best[('this checkout', k, '{}')]['ms'] for k in range(arguments.baseline)]
    summary['baseline'] = {'median_ms': statistics.median(baseline_ms),
                           'triplets_per_scene': tested / len(baseline_ms),
                           'speedup_median': statistics.median(baseline_ms)
                           / statistics.median(core)}
    print(f'naive exhaustive baseline, first {len(baseline_ms)} scenes '
          f'({summary["baseline"]["triplets_per_scene"]:.0f} point triplets each): median '
          f'{summary["baseline"]["median_ms"]:.1f} ms; this checkout '
          f'{summary["baseline"]["speedup_median"]:.0f}x faster')
    with open(os.path.join('out', 'detector_bench.json'), 'w', encoding='utf-8') as stream:
        json.dump(summary, stream, indent=1)


if __name__ == '__main__':
    main()
