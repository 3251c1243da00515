"""The Barrett-type hand in the PyBullet world: palm on a force-limited constraint, fingers on
effort-limited position control, distal joints following their proximal joint.

ROS-free. The palm stands in for an arm: a fixed constraint pulls it towards the palm target
with at most :data:`PALM_MAX_FORCE_N`. Joint targets are held until changed; the distal joints
are servoed to ``distal_coupling`` times the measured proximal angle every step (PyBullet
ignores URDF mimic tags), so a finger stopped by contact stops its distal link too.
"""
from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np

from grasp_executor import hands
from grasp_executor.hands import BarrettModel
from grasp_executor.tactile import PadReading
from sim_bridge import tactile
from sim_bridge.hand_urdf import barrett_urdf
from sim_bridge.trajectories import PalmPath, Trajectory
from sim_bridge.world import TICK_S, SimWorld

PALM_MAX_FORCE_N = 200.0
FINGER_FRICTION = 1.0
SPINNING_FRICTION = 0.003


class ServoedHand:
    """What the simulated hands share: joint targets held until changed, or taken from the
    trajectory being played at every physics step (as a servo controller interpolates), and
    motor commands re-applied before every physics step. Subclasses set ``world``,
    ``targets`` and ``max_efforts`` (every commandable joint) and implement :meth:`apply` with
    the effort limits ``efforts``, and :meth:`pads` (:mod:`sim_bridge.tactile`)."""

    world: SimWorld
    targets: dict[str, float]
    max_efforts: dict[str, float]
    efforts: dict[str, float]
    trajectory: Trajectory | None = None
    on_step: Callable[[], None] | None = None  # called after every physics step (tactile)

    def before_step(self) -> None:
        """Anything a subclass commands at every physics step beside the joints."""

    def set_targets(self, targets: dict[str, float]) -> None:
        """Targets by joint name (rad or m), held from now on (the trajectory played, if any,
        is dropped); refuses joints that cannot be commanded."""
        unknown = set(targets) - set(self.targets)
        if unknown:
            raise ValueError(f'not commandable joints: {sorted(unknown)}')
        self.trajectory = None
        self.targets.update(targets)

    def set_effort_limits(self, limits: dict[str, float]) -> None:
        """Effort limits by joint name (N m or N), capped at the joint's maximum; joints not
        named keep theirs."""
        unknown = set(limits) - set(self.targets)
        if unknown:
            raise ValueError(f'not commandable joints: {sorted(unknown)}')
        self.efforts.update({name: min(float(value), self.max_efforts[name])
                             for name, value in limits.items()})

    def apply(self) -> None:
        raise NotImplementedError

    def joint_states(self) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError

    def pads(self) -> list[tactile.PadSpec]:
        raise NotImplementedError

    def start_trajectory(self, names, positions, times, efforts=None) -> None:
        """Play a trajectory (:mod:`sim_bridge.trajectories`) starting now from the measured
        joint positions; its joints get their maximum efforts back until its efforts say
        else. It replaces the one being played."""
        current = dict(zip(*self.joint_states()[:2], strict=True))
        self.set_effort_limits({name: self.max_efforts[name] for name in names})
        self.trajectory = Trajectory(
            tuple(names), np.asarray(positions, float), np.asarray(times, float),
            self.world.time_s, np.array([current[name] for name in names]),
            None if efforts is None else np.asarray(efforts, float))

    def step(self, seconds: float) -> None:
        """Advance the world, taking targets and effort limits from the trajectory and
        re-applying the motor commands at every physics step."""
        for _ in range(int(round(seconds / self.world.time_step))):
            if self.trajectory is not None:
                self.targets.update(self.trajectory.at(self.world.time_s))
                self.set_effort_limits(self.trajectory.efforts_at(self.world.time_s))
            self.before_step()
            self.apply()
            self.world.step(self.world.time_step)
            if self.on_step is not None:
                self.on_step()


class SimHand(ServoedHand):
    """A Barrett-type hand body in a :class:`SimWorld`; spread and proximal joints are
    commandable, the distal ones follow."""

    def __init__(self, world: SimWorld, model: BarrettModel, position, orientation) -> None:
        self.world, self.model = world, model
        bullet, client = world.bullet, world.client
        folder = world.new_folder()
        path = os.path.join(folder, 'barrett.urdf')
        with open(path, 'w', encoding='utf-8') as stream:
            stream.write(barrett_urdf(model))
        self.body = bullet.loadURDF(path, list(position), list(orientation),
                                    physicsClientId=client)
        self.joints = {bullet.getJointInfo(self.body, j, physicsClientId=client)[1].decode(): j
                       for j in range(bullet.getNumJoints(self.body, physicsClientId=client))}
        for link in range(-1, bullet.getNumJoints(self.body, physicsClientId=client)):
            bullet.changeDynamics(self.body, link, lateralFriction=FINGER_FRICTION,
                                  spinningFriction=SPINNING_FRICTION, physicsClientId=client)
        # Constraint frames are relative to the palm's centre of mass: pin the palm frame.
        inertial = bullet.getDynamicsInfo(self.body, -1, physicsClientId=client)[3]
        self.constraint = bullet.createConstraint(
            self.body, -1, -1, -1, bullet.JOINT_FIXED, [0, 0, 0],
            [-v for v in inertial], list(position), childFrameOrientation=list(orientation),
            physicsClientId=client)
        bullet.changeConstraint(self.constraint, maxForce=PALM_MAX_FORCE_N,
                                physicsClientId=client)
        self.palm_target = (list(position), list(orientation))
        self.palm_path: PalmPath | None = None
        self.targets = {name: 0.0 for name in model.spread_joints + model.proximal_joints}
        self.max_efforts = {name: model.max_effort['spread'] if name in model.spread_joints
                            else model.max_effort['proximal'] for name in self.targets}
        self.efforts = dict(self.max_efforts)
        self.apply()

    @property
    def limits(self) -> dict[str, tuple[float, float]]:
        """Commandable joints (spread and proximal) and their limits (rad)."""
        limits = {name: self.model.spread_limits for name in self.model.spread_joints}
        limits.update({name: self.model.proximal_limits for name in self.model.proximal_joints})
        return limits

    def set_palm_target(self, position, orientation) -> None:
        """Pull the palm towards this pose from now on (the palm path followed, if any,
        is dropped)."""
        self.palm_path = None
        self._pull_palm(position, orientation)

    def start_palm_path(self, positions, orientations, times) -> None:
        """Follow a palm path (:class:`sim_bridge.trajectories.PalmPath`) from the palm's
        target now, its target updated at every physics step; it replaces any path being
        followed."""
        self.palm_path = PalmPath(np.asarray(positions, float), np.asarray(orientations, float),
                                  np.asarray(times, float), self.world.time_s,
                                  *(np.array(v, float) for v in self.palm_target))

    def before_step(self) -> None:
        if self.palm_path is not None:
            self._pull_palm(*self.palm_path.at(self.world.time_s))

    def _pull_palm(self, position, orientation) -> None:
        self.palm_target = (list(position), list(orientation))
        self.world.bullet.changeConstraint(
            self.constraint, list(position), jointChildFrameOrientation=list(orientation),
            maxForce=PALM_MAX_FORCE_N, physicsClientId=self.world.client)

    def apply(self) -> None:
        """Send the motor commands for this step (call before every physics step)."""
        bullet, client, model = self.world.bullet, self.world.client, self.model
        names = list(self.targets)
        bullet.setJointMotorControlArray(
            self.body, [self.joints[n] for n in names], bullet.POSITION_CONTROL,
            targetPositions=[self.targets[n] for n in names],
            forces=[self.efforts[n] for n in names],
            physicsClientId=client)
        proximal = [self.joints[n] for n in model.proximal_joints]
        angles = [state[0] for state in bullet.getJointStates(self.body, proximal,
                                                              physicsClientId=client)]
        low, high = model.distal_limits
        bullet.setJointMotorControlArray(
            self.body, [self.joints[n] for n in model.distal_joints], bullet.POSITION_CONTROL,
            targetPositions=[float(np.clip(model.distal_coupling * a, low, high))
                             for a in angles],
            forces=[model.max_effort['distal']] * 3, physicsClientId=client)

    def pads(self) -> list[tactile.PadSpec]:
        """The distal links' tactile pads."""
        return tactile.barrett_pads(self.model, self.body, self.joints)

    def joint_states(self) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
        """Names, positions (rad), velocities (rad/s) and applied efforts (N m)."""
        names = list(self.model.joint_names)
        states = self.world.bullet.getJointStates(self.body, [self.joints[n] for n in names],
                                                  physicsClientId=self.world.client)
        return (names, np.array([s[0] for s in states]), np.array([s[1] for s in states]),
                np.array([s[3] for s in states]))


class InProcessRobot:
    """The planner's robot interface (:class:`grasp_executor.executor.Robot`) on a simulated
    hand in this process: trajectories as the bridge node plays them, time by stepping the
    world; with ``tactile_pads`` the hand's pads are read (:meth:`tactile`)."""

    def __init__(self, hand: ServoedHand, tactile_pads: bool = False) -> None:
        self.hand = hand
        self.sampler = None
        if tactile_pads:
            self.sampler = tactile.PadSampler(hand.world.bullet, hand.world.client, hand.pads())
            hand.on_step = self.sampler.sample

    def tactile(self) -> dict[str, PadReading] | None:
        """The pads' readings averaged since the last call (None without ``tactile_pads``)."""
        if self.sampler is None:
            return None
        return {r.name: r for r in self.sampler.take(self.hand.world.time_s)}

    def move(self, palm, joints: dict[str, float],
             efforts: dict[str, float] | None = None) -> None:
        """Palm (x, y, z, yaw[, tilt x, tilt y]; facing down, see
        :func:`grasp_executor.hands.palm_quaternion`) and joint targets, at once; the joints'
        efforts capped at ``efforts`` (N m), those not named at their maximum."""
        self.hand.set_palm_target([float(v) for v in palm[:3]], hands.palm_quaternion(palm))
        self.hand.set_targets(dict(joints))
        caps = efforts or {}
        self.hand.set_effort_limits({name: caps.get(name, self.hand.max_efforts[name])
                                     for name in joints})

    def play(self, names, positions, times, efforts) -> None:
        self.hand.start_trajectory(names, positions, times, efforts)

    def joints(self) -> tuple[dict[str, float], dict[str, float]]:
        names, positions, _, efforts = self.hand.joint_states()
        return (dict(zip(names, positions, strict=True)),
                dict(zip(names, efforts, strict=True)))

    def wait(self, seconds: float) -> None:
        """Advance at least ``seconds`` in whole ticks of the bridge node
        (:data:`sim_bridge.world.TICK_S`), as a robot on its clock waits."""
        world = self.hand.world
        end = world.time_s + seconds
        while world.time_s < end - 1e-9:
            self.hand.step(TICK_S)
