"""The simulated hands' physics: PD gains, torque limit, pad friction, contact softness, gravity compensation.

Shared by the bimanual scene (:mod:`typetele.sim.world`) and the library's physics tests of
types (:mod:`typetele.library.physics`), so a type that holds in one holds in the other.
"""

from __future__ import annotations

import mujoco

from typetele.sim import constants as C


def tune_hand(
    hand: mujoco.MjSpec,
    *,
    kp: float = C.HAND_KP,
    kv: float = C.HAND_KV,
    torque_limit: float = C.HAND_TORQUE_LIMIT,
    friction: float = C.HAND_FRICTION,
) -> mujoco.MjSpec:
    """Give every position actuator of ``hand`` the sim's gains (N m/rad, N m s/rad) and torque
    limit (N m), every colliding geom the pads' friction and MuJoCo's default contact softness,
    and every body gravity compensation. Returns ``hand`` (changed in place)."""
    for actuator in hand.actuators:
        actuator.gainprm[0] = kp
        actuator.biasprm[1] = -kp
        actuator.biasprm[2] = -kv
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.forcerange = [-torque_limit, torque_limit]
    for geom in hand.geoms:
        if geom.contype or geom.conaffinity:
            geom.friction = [friction, 0.01, 0.0001]
            # MuJoCo's default contact softness: the menagerie's near-rigid solimp 0.999 ejects small objects
            geom.solref = [0.01, 1.0]
            geom.solimp = [0.9, 0.95, 0.001, 0.5, 2.0]
    for body in hand.bodies[1:]:
        body.gravcomp = 1.0
    return hand


def servo_every_joint(hand: mujoco.MjSpec, name: str) -> None:
    """Replace the actuators of hand model ``name`` with one position servo ``<joint>_act`` per joint.

    A joint that follows another by an equality (a mimic joint) gets none: it follows. A joint
    outside the fingers (a wrist) is servoed too, and the postures hold it at 0. Every joint of a
    family in :data:`~typetele.sim.constants.HAND_ARMATURE` gets that rotor inertia. A model's own
    actuators on tendons (the Shadow's, each driving a finger's two distal joints together) go:
    the postures set every joint, so each joint gets its own servo.
    """
    from typetele.library.transfer import joint_coupling
    from typetele.robots.hands import load_hand

    model = load_hand(name)
    for actuator in list(hand.actuators):
        hand.delete(actuator)
    followers = joint_coupling(model).followers
    for j, joint in enumerate(model.joint_names):
        spec_joint = hand.joint(joint)
        spec_joint.armature = max(float(spec_joint.armature), C.HAND_ARMATURE.get(model.spec.family, 0.0))
        if j in followers:
            continue
        low, high = model.joint_limits[j]
        hand.add_actuator(name=f"{joint}_act", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT,
                          ctrlrange=[low, high], ctrllimited=mujoco.mjtLimited.mjLIMITED_TRUE,
                          gaintype=mujoco.mjtGain.mjGAIN_FIXED, biastype=mujoco.mjtBias.mjBIAS_AFFINE)
