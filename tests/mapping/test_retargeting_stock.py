"""The baseline against stock dex-retargeting: its own LEAP config, on the dex-urdf LEAP URDF, the same human frames.

The stock side is built the way dex-retargeting's users build it
(``RetargetingConfig.set_default_urdf_dir`` + ``load_from_file(leap_hand_<side>.yml).build()``),
and fed what its MediaPipe example feeds it: 21 keypoints put into its operator frame
(the wrist frame it estimates from the wrist and the index and middle knuckles, then
``OPERATOR2MANO``), the yml's keypoint pairs subtracted. The frame estimate is written
here from that example's description. The adapter gets the same keypoints as a
:class:`HandFrame` in TypeTele's wrist frame. Its joint targets must equal the stock
joints passed through the URDF <-> MJCF joint map.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from typetele.devices import HandFrame, SyntheticHand
from typetele.mapping.retargeting import (
    LEAP_URDF_JOINTS,
    OPERATOR_R_WRIST,
    VectorRetargetingMapper,
    stock_config_path,
    stock_retargeting,
)
from typetele.robots import assets, load_hand
from typetele.robots.mirror import REFLECTION

TIPS = [4, 8, 12, 16, 20]
LONG = slice(0, 12)  # index, middle and ring joints in the LEAP joint order


def stock(side: str):
    from dex_retargeting.retargeting_config import RetargetingConfig

    RetargetingConfig.set_default_urdf_dir(str(assets.asset_file("dex-urdf", "leap_hand", "LICENSE.txt").parents[1]))
    return RetargetingConfig.load_from_file(stock_config_path(f"leap_hand_{side}.yml")).build()


def detector_frame(keypoints: np.ndarray) -> np.ndarray:
    """(3, 3) the wrist frame dex-retargeting's hand detector estimates (columns: to the wrist, palm normal, across)."""
    wrist, index, middle = keypoints[[0, 5, 9]]
    centred = np.stack([wrist, index, middle]) - (wrist + index + middle) / 3
    normal = np.linalg.svd(centred)[2][2]
    x = wrist - middle
    x -= (x @ normal) * normal
    x /= np.linalg.norm(x)
    across = np.cross(x, normal)
    if across @ (index - middle) < 0:  # across points from the middle to the index knuckle
        normal, across = -normal, -across
    return np.stack([x, normal, across], axis=1)


def operator_keypoints(keypoints: np.ndarray, side: str) -> np.ndarray:
    from dex_retargeting.constants import OPERATOR2MANO, HandType

    relative = keypoints - keypoints[0]  # the detector measures from the wrist
    return relative @ detector_frame(relative) @ OPERATOR2MANO[HandType[side]]


def to_mjcf(stock_q: np.ndarray, urdf_names: list[str], side: str, signs: dict[str, float] | None = None) -> np.ndarray:
    """Stock joints (URDF order) -> the MJCF hand's joint order, through the joint map."""
    hand = load_hand(f"leap_{side}")
    q = np.zeros(hand.n_joints)
    for urdf_joint, mjcf_joint in LEAP_URDF_JOINTS.items():
        q[hand.joint_index(mjcf_joint)] = (signs or {}).get(urdf_joint, 1.0) * stock_q[urdf_names.index(urdf_joint)]
    return q


def human_stream(side: str, seed: int = 3) -> list[tuple[float, np.ndarray]]:
    """(t, (21, 3) keypoints): a trembling hand opening, closing into grasps, 75% flexion last."""
    hand = SyntheticHand(side=side, tremor_m=0.001, seed=seed)
    grasps = [np.zeros(5), np.array([0.8, 0.85, 0.85, 0.85, 0.85]), np.array([0.75, 0.6, 0.0, 0.0, 0.0]),
              np.array([0.0, 0.7, 0.7, 0.7, 0.7]), np.full(5, 0.75)]
    out, t = [], 0.0
    for a, b in itertools.pairwise(grasps):
        for k in range(20):
            out.append((t, hand.keypoints(a + (b - a) * min(1.0, k / 12), t)))
            t += 1 / 30
    return out


@pytest.fixture(scope="module")
def adapter() -> VectorRetargetingMapper:
    return VectorRetargetingMapper()


def run_both(adapter, side: str, frames, stock_side: str | None = None, mirror: bool = False):
    """(adapter (n, 16), stock mapped (n, 16)) joint targets over ``frames`` (keypoints in ``side``'s wrist frame)."""
    retargeting = stock(stock_side or side)
    names = retargeting.optimizer.robot.dof_joint_names
    indices = retargeting.optimizer.target_link_human_indices
    hand = load_hand(f"leap_{side}")
    adapter.reset()
    ours, theirs = [], []
    for t, keypoints in frames:
        stock_in = keypoints * np.array([1.0, -1.0, 1.0]) if mirror else keypoints  # the right hand it mirrors
        joint_pos = operator_keypoints(stock_in, stock_side or side)
        q_stock = retargeting.retarget(joint_pos[indices[1]] - joint_pos[indices[0]])
        theirs.append(hand.clip(to_mjcf(q_stock, names, side)))
        # the same frame in TypeTele's wrist frame (the detector's frame where the tremor tilts it)
        tips = (joint_pos[TIPS] @ OPERATOR_R_WRIST) * (np.array([1.0, -1.0, 1.0]) if mirror else 1.0)
        ours.append(adapter.map(HandFrame.from_hands(t, **{side: tips})).hand(side))
    return np.array(ours), np.array(theirs)


def test_the_joint_map_gives_the_urdfs_kinematics_on_the_mjcf_hand():
    """At the same joints the MJCF hand's stock links sit where the URDF's are (all measured from ``base``)."""
    retargeting = stock("right")
    robot = retargeting.optimizer.robot
    names = robot.dof_joint_names
    ours = VectorRetargetingMapper(hands={"right": "leap_right"})._retargeters["right"].retargeting.optimizer.robot
    ours_names = [n for i, n in enumerate(ours.model.names) if ours.model.nqs[i] > 0]
    links = ["base", "thumb_tip_head", "index_tip_head", "middle_tip_head", "ring_tip_head"]
    hand = load_hand("leap_right")
    rng = np.random.default_rng(7)
    for _ in range(5):
        q_urdf = rng.uniform(robot.joint_limits[:, 0], robot.joint_limits[:, 1])
        q_mjcf = to_mjcf(q_urdf, names, "right")
        robot.compute_forward_kinematics(q_urdf)
        ours.compute_forward_kinematics(np.array([q_mjcf[hand.joint_index(n)] for n in ours_names]))
        for link in links:
            theirs = robot.get_link_pose(robot.get_link_index(link))[:3, 3]
            mine = ours.get_link_pose(ours.get_link_index(link))[:3, 3]
            np.testing.assert_allclose(mine, theirs, atol=1e-5, err_msg=link)
    base = stock_retargeting("leap_right").link_sites["base"]
    assert base[0] == "palm" and np.linalg.norm(base[1] - [-0.098, -0.038, 0.0]) < 0.005  # the wrist, not the palm


def test_the_operator_frame_is_dex_retargetings():
    """On a steady hand the detector's operator frame is TypeTele's wrist frame turned by OPERATOR_R_WRIST."""
    for side in ("right", "left"):
        keypoints = SyntheticHand(side=side).keypoints(0.4)
        np.testing.assert_allclose(operator_keypoints(keypoints, side), keypoints @ OPERATOR_R_WRIST.T, atol=1e-9)


def test_the_adapter_reproduces_stock_dex_retargeting_on_the_right_leap(adapter):
    ours, theirs = run_both(adapter, "right", human_stream("right"))
    assert np.abs(ours - theirs).max() < 2e-3
    # 75% flexion: the long fingers curl as stock does (the palm-origin adapter summed 2.9 rad here)
    curl = np.abs(ours[-1, LONG]).sum()
    assert curl == pytest.approx(np.abs(theirs[-1, LONG]).sum(), abs=0.1) and curl > 8.0


def test_the_left_hand_is_stock_retargeting_of_the_mirrored_right(adapter):
    """The registry's left LEAP is the right mirrored, so its stock geometry is the right URDF's, mirrored."""
    frames = human_stream("left", seed=5)
    ours, theirs = run_both(adapter, "left", frames, stock_side="right", mirror=True)
    assert np.abs(ours - theirs).max() < 2e-3
    assert np.abs(ours[-1, LONG]).sum() > 8.0
    site = stock_retargeting("leap_left").link_sites["index_tip_head"]
    np.testing.assert_allclose(site[1], REFLECTION @ stock_retargeting("leap_right").link_sites["index_tip_head"][1])


def test_the_left_hand_curls_like_stock_on_the_left_urdf(adapter):
    """dex-urdf's left LEAP is the real left hand (unmirrored finger modules, its base 12 mm off the mirror
    image): abduction and thumb rotation turn the other way, and the curl is within 15% of ours."""
    ours, theirs = run_both(adapter, "left", human_stream("left", seed=5)[-20:])
    flexion = [i for i, n in enumerate(load_hand("leap_left").joint_names) if n[:2] != "th" and n[3:] != "rot"]
    assert np.abs(ours[-1, flexion]).sum() == pytest.approx(np.abs(theirs[-1, flexion]).sum(), rel=0.15)
