"""Pictures of one ``run_trials`` trial: the camera frame the executed plan came from, and
the capture's fingertip and object trajectories (matplotlib, headless)."""
from __future__ import annotations

import cv2
import numpy as np

from grasp_vision import conversions, drawing
from grasp_vision.candidates import Candidates, CandidatesError


def save_frame(path: str, image, document: dict, plan: dict, outcome: str = '') -> bool:
    """The camera ``image`` (a ``sensor_msgs/Image``) with the executed candidates
    ``document``'s regions and the chosen triplet (``plan['rank']``) drawn, with a legend
    and the plan and its ``outcome`` written along the bottom. False when the document is
    not a candidates document or the file cannot be written."""
    try:
        candidates = Candidates.from_document(document)
    except CandidatesError:
        return False
    rank = int(plan['rank']) if 'rank' in plan else None
    source = plan.get('source', plan.get('strategy', ''))
    place = (f"object {plan.get('object_id', '-')}" if rank is None else
             f'published rank {rank + 1}' if rank >= 0 else "the hand's own search")
    caption = f'plan: {source}, {place}; {outcome}'  # ranks counted from 1, as in the labels
    canvas = drawing.annotate_candidates(conversions.image_to_array(image), candidates, rank,
                                         caption)
    return bool(cv2.imwrite(path, cv2.cvtColor(canvas, cv2.COLOR_RGB2BGR)))


def save_phases(path: str, name: str, scene: str, recording) -> None:
    """Two panels: the fingertips' and the object's paths in the x-z plane, and their
    heights over simulated time with the phases marked."""
    import matplotlib
    matplotlib.use('Agg')
    from matplotlib import pyplot

    times = np.array(recording.times)
    objects = np.array(recording.object)
    tips = np.array(recording.tips)
    figure, (path_axes, time_axes) = pyplot.subplots(1, 2, figsize=(11, 4.2))
    for k in range(tips.shape[1]):
        label = f'F{k + 1} tip' if scene == 'overhead' else f'unit {k + 1} tip'
        path_axes.plot(tips[:, k, 0], tips[:, k, 2], lw=1.2, label=label)
        time_axes.plot(times, tips[:, k, 2], lw=1.0, label=label)
    path_axes.plot(objects[:, 0], objects[:, 2], 'k-', lw=2.0, label='object centre')
    time_axes.plot(times, objects[:, 2], 'k-', lw=2.0, label='object centre')
    for start, phase in recording.phases:
        time_axes.axvline(start, color='0.7', lw=0.8)
        time_axes.text(start, time_axes.get_ylim()[1], f' {phase}', rotation=90, va='top',
                       fontsize=7, color='0.3')
    path_axes.set(xlabel='world x (m)', ylabel='world z (m)', title=f'{name}: paths (x-z)')
    path_axes.set_aspect('equal', adjustable='datalim')
    time_axes.set(xlabel='simulated time (s)', ylabel='height z (m)',
                  title='heights and capture phases')
    path_axes.legend(fontsize=7, loc='best')
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    pyplot.close(figure)
