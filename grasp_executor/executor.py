"""Phase execution against a hand, ROS-free: palm moves, and closing until contact.

The robot is reached through a :class:`Robot` (the planner node adapts topics to it, tests
adapt the simulated hand). Palm moves are interpolated in straight lines. In a ``close``
phase each proximal joint advances in small steps (flexing, or opening for a finger whose
``senses`` entry is -1) until its finger has contact -- its effort exceeds
``contact_effort`` or it lags its command by ``stall_rad`` (motion stopped) -- and is then
held ``squeeze_rad`` (times the phase's ``force_weights``, which balance the closing forces)
past the angle where it stopped, like the Barrett's TorqueSwitch; fingers that reach their
planned angle without contact fail the phase.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from grasp_executor.capture import Phase


class Robot(Protocol):
    def move(self, palm: tuple[float, float, float, float], joints: dict[str, float]) -> None:
        """Command the palm (x, y, z, yaw; palm facing down) and joint targets."""

    def joints(self) -> tuple[dict[str, float], dict[str, float]]:
        """Current joint positions and efforts by name."""

    def wait(self, seconds: float) -> None:
        """Let ``seconds`` pass (simulated or real)."""


@dataclass(frozen=True)
class ExecutionSettings:
    move_step_m: float = 0.01
    move_period_s: float = 0.03
    close_step_rad: float = 0.02
    close_period_s: float = 0.02
    contact_effort: float = 0.8
    stall_rad: float = 0.3
    squeeze_rad: float = 0.12
    settle_s: float = 0.3


def execute(robot: Robot, phases: list[Phase], proximal_joints: tuple[str, ...],
            settings: ExecutionSettings = ExecutionSettings(),
            tip_drop: Callable[[dict[str, float]], float] | None = None
            ) -> tuple[bool, str, str]:
    """Run the phases; returns (success, phase reached, message).

    ``tip_drop(angles)`` gives the fingertips' mean drop below the palm (m) at proximal angles;
    with it, the palm follows the closing fingers so the tips stay at the close phase's
    ``tip_height_m``, and the later phases keep the palm height reached.
    """
    palm = None
    shift = 0.0  # how far the close phase moved the palm from its planned height
    joints: dict[str, float] = {}
    for phase in phases:
        target = tuple(phase.targets['palm'])
        if phase.name == 'close':
            weights = phase.conditions.get('force_weights', {})
            senses = phase.conditions.get('senses', {})
            height = phase.conditions.get('tip_height_m')
            follow = None if tip_drop is None or height is None else (
                lambda command, height=height: height + tip_drop(command))
            ok, message, joints, target = _close(robot, target, joints, phase.targets['joints'],
                                                 proximal_joints, weights, senses, settings,
                                                 follow)
            if not ok:
                return False, phase.name, message
            shift = target[2] - phase.targets['palm'][2]
        else:
            joints = {**joints, **{k: v for k, v in phase.targets['joints'].items()
                                   if phase.name in ('approach', 'descend')
                                   or k not in proximal_joints}}
            if palm is not None and phase.name not in ('approach', 'descend'):
                target = (*target[:2], target[2] + shift, *target[3:])
            _move(robot, palm, target, joints, settings)
        palm = target
        robot.wait(settings.settle_s)
    return True, phases[-1].name, 'done'


def _move(robot, start, target, joints, settings) -> None:
    if start is None:
        robot.move(target, joints)
        return
    start, end = np.array(start), np.array(target)
    steps = max(1, int(np.ceil(np.linalg.norm(end[:3] - start[:3]) / settings.move_step_m)))
    for k in range(1, steps + 1):
        robot.move(tuple(start + (end - start) * k / steps), joints)
        robot.wait(settings.move_period_s)


def _close(robot, palm, joints, planned, proximal, weights, senses, settings, follow):
    command = {name: joints.get(name, 0.0) for name in proximal}
    contact = {name: False for name in proximal}

    def palm_at(command):
        return palm if follow is None else (*palm[:2], follow(command), *palm[3:])

    while not all(contact.values()):
        for name in proximal:
            if not contact[name]:
                step = senses.get(name, 1) * settings.close_step_rad
                command[name] = _toward(command[name] + step, planned[name], senses.get(name, 1))
        robot.move(palm_at(command), {**joints, **command})
        robot.wait(settings.close_period_s)
        positions, efforts = robot.joints()
        for name in proximal:
            if contact[name]:
                continue
            sense = senses.get(name, 1)
            if abs(efforts[name]) > settings.contact_effort or \
                    sense * (command[name] - positions[name]) > settings.stall_rad:
                contact[name] = True
                command[name] = positions[name] + sense * settings.squeeze_rad * weights.get(
                    name, 1.0)
            elif command[name] == planned[name]:
                return False, f'{name} reached {planned[name]:.2f} rad without contact', \
                    joints, palm
    reached = palm_at({name: positions[name] for name in proximal})
    robot.move(reached, {**joints, **command})
    return True, 'contact', {**joints, **command}, reached


def _toward(value: float, limit: float, sense: int) -> float:
    """``value`` clipped so it does not pass ``limit`` in the direction ``sense``."""
    return min(value, limit) if sense > 0 else max(value, limit)
