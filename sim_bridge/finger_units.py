"""The two-finger-unit hand for standing objects (SPEC 3.4) in the simulator: URDF and
simulation of :class:`grasp_executor.hands.FingerUnitsModel`.

Each unit is a fingertip sphere at the end of a rod along -y, carried by three prismatic
joints (x, z, y) from a fixed base, so the tip moves in straight lines to any point near the
triangle's plane and approaches the prism along its axis. Joint positions are the tip's
offsets from its home point (world frame, metres); efforts are forces (N) and limit how hard
a tip pushes, so a tip stops on contact. ROS-free; PyBullet comes from the world.
"""
from __future__ import annotations

import os

import numpy as np

from grasp_executor.hands import FingerUnitsModel
from sim_bridge import tactile
from sim_bridge.hand_sim import ServoedHand
from sim_bridge.world import SimWorld

SPINNING_FRICTION = 0.003
LINK_MASS_KG = 0.05


def _unit_urdf(model: FingerUnitsModel, index: int) -> str:
    names = model.joints[index]
    axes = ('1 0 0', '0 0 1', '0 1 0')
    links = [f'fu{index + 1}_base', f'fu{index + 1}_x', f'fu{index + 1}_z', f'fu{index + 1}_tip']
    r, length, tip = model.rod_radius, model.rod_length, model.tip_radius
    parts = ['<?xml version="1.0"?>\n<robot name="finger_unit">\n']
    for k, link in enumerate(links):
        inertial = (f'<inertial><mass value="{LINK_MASS_KG}"/><inertia ixx="1e-5" iyy="1e-5" '
                    'izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial>')
        geometry = ''
        if k == 3:
            geometry = (f'<collision><geometry><sphere radius="{tip}"/></geometry></collision>'
                        f'<visual><geometry><sphere radius="{tip}"/></geometry></visual>'
                        f'<collision><origin xyz="0 {length / 2 + tip} 0" rpy="1.5708 0 0"/>'
                        f'<geometry><cylinder radius="{r}" length="{length}"/></geometry>'
                        f'</collision><visual><origin xyz="0 {length / 2 + tip} 0" '
                        f'rpy="1.5708 0 0"/><geometry><cylinder radius="{r}" '
                        f'length="{length}"/></geometry></visual>')
        parts.append(f'  <link name="{link}">{inertial}{geometry}</link>\n')
    for k in range(3):
        low, high = model.limits[k]
        parts.append(f"""  <joint name="{names[k]}" type="prismatic">
    <parent link="{links[k]}"/><child link="{links[k + 1]}"/><axis xyz="{axes[k]}"/>
    <limit lower="{low}" upper="{high}" effort="{model.max_effort}" velocity="0.5"/>
  </joint>
""")
    parts.append('</robot>\n')
    return ''.join(parts)


class SimFingerUnits(ServoedHand):
    """Both finger units in a :class:`SimWorld`, with the interface of the simulated hand."""

    def __init__(self, world: SimWorld, model: FingerUnitsModel) -> None:
        self.world, self.model = world, model
        bullet, client = world.bullet, world.client
        folder = world.new_folder()
        self.bodies, self.joints = [], {}
        for index, home in enumerate(model.homes):
            path = os.path.join(folder, f'unit{index + 1}.urdf')
            with open(path, 'w', encoding='utf-8') as stream:
                stream.write(_unit_urdf(model, index))
            body = bullet.loadURDF(path, list(home), useFixedBase=True, physicsClientId=client)
            self.bodies.append(body)
            for joint in range(bullet.getNumJoints(body, physicsClientId=client)):
                name = bullet.getJointInfo(body, joint, physicsClientId=client)[1].decode()
                self.joints[name] = (body, joint)
            bullet.changeDynamics(body, 2, lateralFriction=1.0,
                                  spinningFriction=SPINNING_FRICTION, physicsClientId=client)
        self.targets = {name: 0.0 for name in model.joint_names}
        self.max_efforts = {name: model.max_effort for name in model.joint_names}
        self.efforts = dict(self.max_efforts)
        self.apply()

    @property
    def limits(self) -> dict[str, tuple[float, float]]:
        return {name: self.model.limits[k] for unit in self.model.joints
                for k, name in enumerate(unit)}

    def apply(self) -> None:
        """Motor commands and gravity compensation of the moving links for this step, so the
        effort limits are what the tips can push with."""
        bullet, client = self.world.bullet, self.world.client
        for body in self.bodies:
            for link in range(3):
                bullet.applyExternalForce(body, link, [0.0, 0.0, LINK_MASS_KG * 9.81],
                                          bullet.getLinkState(body, link,
                                                              physicsClientId=client)[0],
                                          bullet.WORLD_FRAME, physicsClientId=client)
            names = [n for n, (b, _) in self.joints.items() if b == body]
            bullet.setJointMotorControlArray(
                body, [self.joints[n][1] for n in names], bullet.POSITION_CONTROL,
                targetPositions=[self.targets[n] for n in names],
                forces=[self.efforts[n] for n in names], positionGains=[0.3] * len(names),
                physicsClientId=client)

    def pads(self) -> list[tactile.PadSpec]:
        """The tip spheres' tactile pads."""
        return tactile.finger_unit_pads(self.model, self.bodies)

    def tip_positions(self) -> np.ndarray:
        """World positions (2, 3) of the fingertip centres."""
        bullet, client = self.world.bullet, self.world.client
        return np.array([bullet.getLinkState(body, 2, physicsClientId=client)[4]
                         for body in self.bodies])

    def joint_states(self) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray]:
        bullet, client = self.world.bullet, self.world.client
        names = list(self.model.joint_names)
        states = [bullet.getJointState(*self.joints[n], physicsClientId=client) for n in names]
        return (names, np.array([s[0] for s in states]), np.array([s[1] for s in states]),
                np.array([s[3] for s in states]))
