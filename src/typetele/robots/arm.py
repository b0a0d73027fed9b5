"""The Kinova Gen3 7-DoF arm from the menagerie."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from typetele.robots import assets

ARM_NAME = "kinova_gen3"
FLANGE_SITE = "attachment_site"


@dataclass(frozen=True, kw_only=True, eq=False)
class ArmModel:
    """A compiled arm.

    Attributes:
        model: MuJoCo model of the arm alone, base at the world origin.
        joint_names: (7,) in model order.
        joint_limits: (7, 2) rad; unlimited continuous joints get (-inf, inf).
        flange_site: name of the site where a hand is mounted.
    """

    name: str
    model: mujoco.MjModel
    joint_names: tuple[str, ...]
    joint_limits: npt.NDArray[np.float64]
    flange_site: str = FLANGE_SITE


def build_arm_spec() -> mujoco.MjSpec:
    """Uncompiled Gen3 model (menagerie ``kinova_gen3/gen3.xml``)."""
    return mujoco.MjSpec.from_file(str(assets.menagerie_file("kinova_gen3", "gen3.xml")))


@functools.cache
def load_arm() -> ArmModel:
    """Compiled :class:`ArmModel` of the Kinova Gen3 (cached per process)."""
    model = build_arm_spec().compile()
    names = tuple(model.joint(j).name for j in range(model.njnt))
    limits = np.where(model.jnt_limited[:, None].astype(bool), model.jnt_range, np.array([-np.inf, np.inf])).astype(
        np.float64
    )
    return ArmModel(name=ARM_NAME, model=model, joint_names=names, joint_limits=limits)
