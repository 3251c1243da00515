"""Simulator speed: physics step time, render time, real-time factor with a camera.

    .venv/bin/python bench/sim_bench.py [--seconds 5] [--repeats 3]

The world holds the table, a ring and the Barrett-type hand (palm on its constraint, fingers
servoed every step). For camera rates of 5 and 30 Hz (simulated time) it simulates
``--seconds`` and reports the real-time factor (simulated / wall seconds), as the median of
``--repeats`` runs, next to the median step and 640x480 render times.
"""
from __future__ import annotations

import argparse
import pathlib
import statistics
import time

import numpy as np

from grasp_executor import hands
from sim_bridge import hand_sim, library, world

CONFIG = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'barrett_bh8_282.yaml'


def run(seconds: float, camera_hz: float) -> tuple[float, list[float], list[float]]:
    sim = world.SimWorld()
    try:
        sim.add_object(library.resolve('ring'))
        hand = hand_sim.SimHand(sim, hands.load_barrett(str(CONFIG)), (0.0, 0.4, 0.3),
                                sim.bullet.getQuaternionFromEuler([np.pi, 0.0, 0.0]))
        camera = world.overhead_camera()
        steps, renders = [], []
        next_frame = 0.0
        started = time.perf_counter()
        while sim.time_s < seconds:
            tick = time.perf_counter()
            hand.step(sim.time_step)
            steps.append(time.perf_counter() - tick)
            if sim.time_s >= next_frame:
                next_frame += 1.0 / camera_hz
                tick = time.perf_counter()
                sim.render(camera)
                renders.append(time.perf_counter() - tick)
        return seconds / (time.perf_counter() - started), steps, renders
    finally:
        sim.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=5.0)
    parser.add_argument('--repeats', type=int, default=3)
    arguments = parser.parse_args()
    for camera_hz in (5.0, 30.0):
        results = [run(arguments.seconds, camera_hz) for _ in range(arguments.repeats)]
        factor = statistics.median(r[0] for r in results)
        step_us = statistics.median(s for r in results for s in r[1]) * 1e6
        render_ms = statistics.median(s for r in results for s in r[2]) * 1e3
        print(f'camera {camera_hz:4.0f} Hz: real-time factor {factor:5.1f}x   physics step '
              f'{step_us:5.0f} us   render {render_ms:5.1f} ms per 640x480 frame')


if __name__ == '__main__':
    main()
