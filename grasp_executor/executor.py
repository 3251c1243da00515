"""Phase execution against a hand, ROS-free: palm moves, and closing until contact.

The robot is reached through a :class:`Robot` (the planner node adapts topics to it, tests
adapt the simulated hand). Palm moves are interpolated in straight lines. In a ``close``
phase each proximal joint advances in small steps until its finger has contact -- its effort
exceeds ``contact_effort`` or it lags its command by ``stall_rad`` (motion stopped) -- and is
then held ``squeeze_rad`` (times the phase's ``force_weights``, which balance the closing
forces) past the angle where it stopped, like the Barrett's TorqueSwitch;
fingers that reach their planned angle without contact fail the phase.
"""
from __future__ import annotations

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
            settings: ExecutionSettings = ExecutionSettings()) -> tuple[bool, str, str]:
    """Run the phases; returns (success, phase reached, message)."""
    palm = None
    joints: dict[str, float] = {}
    for phase in phases:
        target = tuple(phase.targets['palm'])
        if phase.name == 'close':
            weights = phase.conditions.get('force_weights', {})
            ok, message, joints = _close(robot, target, joints, phase.targets['joints'],
                                         proximal_joints, weights, settings)
            if not ok:
                return False, phase.name, message
        else:
            joints = {**joints, **{k: v for k, v in phase.targets['joints'].items()
                                   if phase.name in ('approach', 'descend')
                                   or k not in proximal_joints}}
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


def _close(robot, palm, joints, planned, proximal, weights, settings):
    command = {name: joints.get(name, 0.0) for name in proximal}
    contact = {name: False for name in proximal}
    while not all(contact.values()):
        for name in proximal:
            if not contact[name]:
                command[name] = min(command[name] + settings.close_step_rad, planned[name])
        robot.move(palm, {**joints, **command})
        robot.wait(settings.close_period_s)
        positions, efforts = robot.joints()
        for name in proximal:
            if contact[name]:
                continue
            if abs(efforts[name]) > settings.contact_effort or \
                    command[name] - positions[name] > settings.stall_rad:
                contact[name] = True
                command[name] = positions[name] + settings.squeeze_rad * weights.get(name, 1.0)
            elif command[name] >= planned[name]:
                return False, f'{name} reached {planned[name]:.2f} rad without contact', joints
    robot.move(palm, {**joints, **command})
    return True, 'contact', {**joints, **command}
