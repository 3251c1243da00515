"""The finger units' guarded moves against a fake robot (ROS-free, no physics): a stall
against a face is a touch, a tip that only waits for late commands is not."""
import numpy as np
import pytest

from grasp_executor import executor, hands

UNITS = hands.load_finger_units(hands.default_hand_config('finger_units'))
BACK_FACE_Y = 0.03  # world y of the face the probe from behind runs into


class FaceRobot:
    """Finger units whose commands take effect only every ``bunch``-th wait (late, in
    bunches, as from a loaded machine) and whose left unit's y joint stops at a face at
    world y ``face_y``, where its motor then pushes with its whole effort limit (efforts are
    the force each motor applies along its axis)."""

    def __init__(self, face_y, bunch=1):
        self.names = list(UNITS.joint_names)
        self.commanded = dict.fromkeys(self.names, 0.0)
        self.positions = dict.fromkeys(self.names, 0.0)
        self.limits = dict.fromkeys(self.names, UNITS.max_effort)
        left = int(np.argmin(np.array(UNITS.homes)[:, 0]))
        self.y_joint = UNITS.joints[left][2]  # joint order x, z, y
        self.stop = face_y + UNITS.tip_radius - UNITS.homes[left][1]
        self.bunch, self.waits = bunch, 0

    def play(self, names, positions, times, efforts):
        self.commanded.update(zip(names, np.asarray(positions, float)[-1], strict=True))
        if efforts is not None:
            self.limits.update(zip(names, np.asarray(efforts, float)[-1], strict=True))

    def wait(self, seconds):
        self.waits += 1
        if self.waits % self.bunch == 0:
            self.positions = dict(self.commanded)
            self.positions[self.y_joint] = max(self.positions[self.y_joint], self.stop)

    def joints(self):
        efforts = dict.fromkeys(self.names, 0.0)
        if self.commanded[self.y_joint] < self.stop - 1e-9 and \
                self.positions[self.y_joint] <= self.stop + 1e-12:
            efforts[self.y_joint] = -self.limits[self.y_joint]  # pressing along -y
        return dict(self.positions), efforts


@pytest.mark.parametrize('bunch', [1, 3, 25])
def test_the_probe_from_behind_finds_the_face_whatever_the_commands_delay(bunch):
    robot = FaceRobot(BACK_FACE_Y, bunch)
    face = executor.probe_back_face(robot, UNITS, np.array([0.0, 0.03]), -0.05, 0.15)
    # the touch registers within a window of steps (6 x 0.15 mm) of the face, never early
    assert BACK_FACE_Y - 0.0002 <= face <= BACK_FACE_Y + 0.0012


def test_a_free_tip_waiting_for_late_commands_touches_nothing():
    robot = FaceRobot(-1.0, bunch=25)  # no face within the unit's reach
    with pytest.raises(ValueError, match='touched no back face'):
        executor.probe_back_face(robot, UNITS, np.array([0.0, 0.03]), -0.02, 0.15)
