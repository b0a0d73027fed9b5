"""Numbers of the simulated bimanual setup (SI units; quaternions wxyz).

The layout follows the paper's rig: two Kinova Gen3 arms mounted side by side at
the back edge of a table, a LEAP hand on each flange, and a RealSense L515 facing
the robot across the table.
"""

from __future__ import annotations

import numpy as np

from typetele.robots.fingers import Side

# ---------------------------------------------------------------- physics
TIMESTEP = 0.002  # s; small enough for stable fingertip grasps
ARM_SERVO_DECIMATION = 5  # physics steps per arm servo update (the arm's own 100 Hz loop at 2 ms)
IMPRATIO = 10.0  # elliptic-cone friction impedance ratio (less slip in grasps)

# ---------------------------------------------------------------- table
TABLE_Z = 0.75  # m, table top height above the floor
TABLE_CENTER = np.array([0.42, 0.0])  # m, x-y centre of the top
TABLE_HALF = np.array([0.58, 0.85, 0.025])  # m, half sizes (x, y, thickness)

# ---------------------------------------------------------------- arms
ARM_BASE_Y = 0.30  # m, |y| of each arm's base
ARM_BASE_X = -0.02  # m
ARM_MOUNT_HEIGHT = 0.012  # m, the arm's base frame above the top of its pedestal
#: Kinova Gen3 (7 DoF) reach, m (the vendor's specification: 902 mm).
ARM_REACH = 0.902
#: The workspace box keeps palm targets this far above the table top, m.
PALM_TABLE_CLEARANCE = 0.05
#: world_T_base position of each arm (bases upright, facing +x across the table).
ARM_BASE_POS: dict[Side, np.ndarray] = {
    "left": np.array([ARM_BASE_X, ARM_BASE_Y, TABLE_Z]),
    "right": np.array([ARM_BASE_X, -ARM_BASE_Y, TABLE_Z]),
}
#: Joint posture the arms start from (and the IK's null-space pull), rad.
ARM_HOME_Q = np.array([0.0, 0.35, 3.14, -2.0, 0.0, -0.85, 1.57])
#: Where each palm starts, world frame: above the table, palm down, fingers forward (+x).
PALM_START_POS: dict[Side, np.ndarray] = {
    "left": np.array([0.36, 0.26, TABLE_Z + 0.28]),
    "right": np.array([0.36, -0.26, TABLE_Z + 0.28]),
}

# ---------------------------------------------------------------- hands
#: Hand mounted dorsally on the flange: palm z (the back of the hand) faces the flange,
#: fingers along flange x. flange_T_palm per side (the left hand is the mirror image).
HAND_MOUNT_QUAT = np.array([0.0, 1.0, 0.0, 0.0])  # 180 deg about flange x
HAND_MOUNT_POS: dict[Side, np.ndarray] = {
    "left": np.array([0.045, 0.035, 0.024]),
    "right": np.array([0.045, -0.035, 0.024]),
}
#: Position-actuator gains of the simulated LEAP joints. The menagerie's kp=3 N m/rad
#: cannot hold the 1.5 kg kettle; these are stiffer than the real Dynamixel defaults.
HAND_KP = 6.0  # N m / rad
HAND_KV = 0.1  # N m s / rad
HAND_TORQUE_LIMIT = 1.2  # N m per joint (the reported effort saturates here)
# kg m^2: rotor inertia given to every joint of a hand family whose model has none and whose links
# ring apart at the servo's torque limit at the 2 ms step without it (the Inspire's phalanges; the
# value is the Shadow model's own). LEAP's thumb tip rings too when told past -0.2 rad, but LEAP,
# like Allegro (whose scripted pick-and-place drops the ball with it), keeps its model's zero: the
# task proofs and Tables 1-2 were measured on those.
HAND_ARMATURE: dict[str, float] = {"inspire": 2e-4}
HAND_FRICTION = 1.0  # sliding friction of every hand geom (rubber-covered pads)

# ---------------------------------------------------------------- camera (RealSense L515)
#: The L515 depth stream at 640x480 has a 70 x 55 deg field of view, i.e. about
#: fx = fy = 460 px with the principal point at the image centre. RGB is rendered
#: registered to depth with the same intrinsics.
CAMERA_WIDTH = 640
CAMERA_HEIGHT = 480
CAMERA_FY = 460.0  # px
CAMERA_POS = np.array([1.32, 0.0, 1.72])  # m, across the table, looking back at the robot
CAMERA_LOOKAT = np.array([0.34, 0.0, 0.88])  # m
CAMERA_DEPTH_RANGE = (0.25, 9.0)  # m, L515 working range; depth outside is 0
