"""``grasp_vision_interfaces/TactileState`` to and from typed pad readings
(:class:`grasp_executor.tactile.PadReading`), the only place either side sees the message."""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point, Vector3
from std_msgs.msg import Header

from grasp_executor.tactile import PadReading, reading_problem
from grasp_vision.conversions import stamp_seconds
from grasp_vision_interfaces.msg import TactilePad, TactileState


def readings_to_message(readings: list[PadReading], header: Header) -> TactileState:
    """One message of all pads under ``header`` (its stamp is the readings' instant)."""
    pads = []
    for reading in readings:
        rows, cols = reading.pressures.shape
        pads.append(TactilePad(
            name=reading.name, frame_id=reading.frame_id, rows=rows, cols=cols,
            pressures=[float(v) for v in reading.pressures.ravel()],
            contact=Point(x=float(reading.contact[0]), y=float(reading.contact[1]),
                          z=float(reading.contact[2])),
            normal_force_n=float(reading.normal_force_n),
            shear_n=Vector3(x=float(reading.shear_n[0]), y=float(reading.shear_n[1]),
                            z=float(reading.shear_n[2])),
            in_contact=bool(reading.in_contact)))
    return TactileState(header=header, pads=pads)


def message_to_readings(message: TactileState
                        ) -> tuple[dict[str, PadReading], list[tuple[str, str]]]:
    """The usable pads of a message by name, and (key, message) for each pad refused (a
    size that does not match rows x cols, a repeated name, or :func:`reading_problem`)."""
    stamp = stamp_seconds(message.header.stamp)
    readings: dict[str, PadReading] = {}
    problems: list[tuple[str, str]] = []
    for pad in message.pads:
        if len(pad.pressures) != pad.rows * pad.cols:
            problems.append(('size', f'pad {pad.name!r}: {len(pad.pressures)} pressures for '
                             f'{pad.rows} x {pad.cols} taxels'))
            continue
        if pad.name in readings:
            problems.append(('repeated', f'pad {pad.name!r} appears twice in one message'))
            continue
        reading = PadReading(
            pad.name, pad.frame_id,
            np.array(pad.pressures, float).reshape(pad.rows, pad.cols),
            np.array([pad.contact.x, pad.contact.y, pad.contact.z]), float(pad.normal_force_n),
            np.array([pad.shear_n.x, pad.shear_n.y, pad.shear_n.z]), bool(pad.in_contact),
            stamp)
        problem = reading_problem(reading)
        if problem is not None:
            problems.append(problem)
            continue
        readings[pad.name] = reading
    return readings, problems
