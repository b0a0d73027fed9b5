"""The baseline: dex-retargeting's own vector retargeting of the LEAP hand, on the MJCF hand the simulation drives.

Everything that defines the baseline comes from the installed ``dex-retargeting``
package's teleoperation config for the hand (``configs/teleop/leap_hand_<side>.yml``):
the vectors' origin and task links (``base``, the wrist, to the ``*_tip_head``
fingertip links), the human keypoint indices, ``scaling_factor``, ``low_pass_alpha``
and the optimiser's defaults. Its links live on the dex-urdf URDF; they are placed on
the MJCF model the simulation uses through the URDF <-> MJCF joint map
(:data:`LEAP_URDF_JOINTS`): at equal joint angles both models have the same
kinematics, so a URDF link fixed to a moving link becomes a site at the same place on
the matching MJCF body. The optimisation is dex-retargeting's own
:class:`VectorOptimizer` + :class:`SeqRetargeting`, with the URDF's joint limits (the
output is then clipped to the MJCF's actuator ranges).

Human vectors arrive in TypeTele's wrist frame (:mod:`typetele.devices.hand_input`) and
are turned into dex-retargeting's operator frame (:data:`OPERATOR_R_WRIST`, what its
hand detector hands to the retargeter), which its configs take as the URDF root
link's frame, then into the MJCF palm frame.

The left LEAP of the registry is the right one mirrored (:mod:`typetele.robots.mirror`);
its stock links are the right URDF's, mirrored the same way.
"""

from __future__ import annotations

import functools
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt

from typetele.devices.hand_input import HandFrame, side_index
from typetele.errors import TypeteleError, UnknownNameError
from typetele.mapping.base import JointTargets, MappedHands
from typetele.mapping.errors import MappingError
from typetele.mapping.interpolation import DEFAULT_HANDS
from typetele.robots.hands import HandModel, build_hand_spec, load_hand
from typetele.robots.mirror import REFLECTION

FloatArray = npt.NDArray[np.float64]

#: dex-urdf LEAP joint -> the menagerie MJCF joint with the same axis, zero and sense.
LEAP_URDF_JOINTS: dict[str, str] = {
    "1": "if_mcp", "0": "if_rot", "2": "if_pip", "3": "if_dip",
    "5": "mf_mcp", "4": "mf_rot", "6": "mf_pip", "7": "mf_dip",
    "9": "rf_mcp", "8": "rf_rot", "10": "rf_pip", "11": "rf_dip",
    "12": "th_cmc", "13": "th_axl", "14": "th_mcp", "15": "th_ipl",
}  # fmt: skip

#: (3, 3) TypeTele's wrist frame -> dex-retargeting's operator frame. Its hand detector
#: estimates the wrist frame from the wrist and the index and middle knuckles and applies
#: ``OPERATOR2MANO``; for either hand that gives x out of the palm (palmar), y along
#: TypeTele's +y (towards the thumb on a right hand, the little finger on a left) and z
#: from the wrist towards the middle knuckle.
OPERATOR_R_WRIST: FloatArray = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])

_HUMAN_MIRROR = np.diag([1.0, -1.0, 1.0])  # a left human hand is the right one mirrored (hand_input's frames)
MANO_TIP_ROWS = (4, 8, 12, 16, 20)  # thumb .. little fingertips among the 21 MANO-order keypoints


@dataclass(frozen=True, kw_only=True)
class StockSource:
    """Where a hand's stock dex-retargeting config is and how its URDF maps onto the MJCF hand.

    Attributes:
        config: the yml file in ``dex_retargeting/configs/teleop``; its ``urdf_path`` is read
            under ``TYPETELE_ROBOT_ASSETS/dex-urdf``.
        palm_link: the URDF link whose frame is the MJCF hand's palm frame.
        joints: URDF joint -> MJCF joint (same angle, same motion).
        mirror_of: for a hand built by mirroring another registry hand, that hand; its
            source's URDF geometry is used, mirrored.
    """

    config: str
    palm_link: str = ""
    joints: Mapping[str, str] | None = None
    mirror_of: str | None = None


STOCK_SOURCES: dict[str, StockSource] = {
    "leap_right": StockSource(config="leap_hand_right.yml", palm_link="palm_lower", joints=LEAP_URDF_JOINTS),
    "leap_left": StockSource(config="leap_hand_left.yml", mirror_of="leap_right"),
}


@dataclass(frozen=True, kw_only=True)
class StockRetargeting:
    """dex-retargeting's settings for one hand, placed on its MJCF model.

    Attributes:
        hand: the registry hand.
        config: the vendor's parsed :class:`RetargetingConfig` (its yml, as the package reads it).
        link_sites: URDF link name -> (MJCF body, (3,) m position in that body).
        limits: (n_joints, 2) rad, the URDF's joint limits in the MJCF joint order.
        operator_T_palm: (4, 4) the MJCF palm's pose in the operator frame, which is the URDF root
            link's frame (``base``, at the wrist): the robot's vectors are measured there.
        variables: the MJCF joints in the URDF's joint order, the order of the optimiser's variables.
    """

    hand: str
    config: Any
    link_sites: dict[str, tuple[str, FloatArray]]
    limits: FloatArray
    operator_T_palm: FloatArray
    variables: tuple[str, ...]

    @property
    def palm_R_wrist(self) -> FloatArray:
        """(3, 3) human wrist-frame vectors -> MJCF palm frame."""
        return self.operator_T_palm[:3, :3].T @ OPERATOR_R_WRIST


def _require_dex_retargeting() -> Any:
    try:
        import pinocchio
        from dex_retargeting import optimizer, optimizer_utils, robot_wrapper, seq_retarget
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise TypeteleError(
            f"the retargeting baseline needs dex-retargeting and pinocchio ({exc}); "
            "install them with `pip install dex-retargeting pin six`"
        ) from exc
    return pinocchio, optimizer, optimizer_utils, robot_wrapper, seq_retarget


def stock_config_path(name: str) -> Path:
    """Path of dex-retargeting's teleop config ``name`` (e.g. ``leap_hand_right.yml``) in the installed package."""
    import dex_retargeting

    path = Path(dex_retargeting.__file__).parent / "configs" / "teleop" / name
    if not path.is_file():
        raise MappingError(f"dex-retargeting has no teleop config {name!r} (looked for {path})")
    return path


def _pose(placement: Any) -> FloatArray:
    """(4, 4) homogeneous matrix of a pinocchio SE3."""
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = placement.rotation, placement.translation
    return out


_LinkSites = dict[str, tuple[str, FloatArray]]


def _urdf_links(hand: str, source: StockSource, urdf_path: Path,
                links: list[str]) -> tuple[_LinkSites, FloatArray, dict[str, FloatArray], tuple[str, ...]]:
    """Where ``links`` of ``source``'s URDF sit on the MJCF hand, the palm in the URDF, its limits and order.

    Returns ``({link: (MJCF body, (3,) m in it)}, (4, 4) root_T_palm, {MJCF joint: (2,) rad}, MJCF joint names
    in the URDF's joint order)``.
    """
    pin = _require_dex_retargeting()[0]
    assert source.joints is not None
    urdf = pin.buildModelFromUrdf(str(urdf_path))
    data = urdf.createData()
    pin.framesForwardKinematics(urdf, data, pin.neutral(urdf))
    names = [f.name for f in urdf.frames]
    if source.palm_link not in names:
        raise MappingError(f"{urdf_path.name}: no link {source.palm_link!r} for the palm")
    root_T_palm = _pose(data.oMf[urdf.getFrameId(source.palm_link)])
    model = load_hand(hand).model
    mj = mujoco.MjData(model)
    mujoco.mj_kinematics(model, mj)  # q = 0, which the joint map keeps at 0
    sites: dict[str, tuple[str, FloatArray]] = {}
    for link in links:
        if link not in names:
            raise MappingError(f"{urdf_path.name}: no link {link!r} (named in {source.config})")
        frame = urdf.frames[urdf.getFrameId(link)]
        joint = urdf.names[frame.parentJoint]
        if frame.parentJoint == 0:  # fixed to the palm
            body = load_hand(hand).spec.palm_body
        elif joint in source.joints:
            body = model.body(model.jnt_bodyid[model.joint(source.joints[joint]).id]).name
        else:
            raise MappingError(f"{urdf_path.name}: joint {joint!r} (moving {link!r}) is not in the joint map")
        palm_p = (np.linalg.inv(root_T_palm) @ _pose(data.oMf[urdf.getFrameId(link)]))[:3, 3]
        body_id = model.body(body).id
        rot = mj.xmat[body_id].reshape(3, 3)
        sites[link] = (body, rot.T @ (palm_p - mj.xpos[body_id]))
    limits = {}
    for urdf_joint, mj_joint in source.joints.items():
        j = urdf.getJointId(urdf_joint)
        if j >= urdf.njoints:
            raise MappingError(f"{urdf_path.name}: no joint {urdf_joint!r} from the joint map")
        q = urdf.joints[j].idx_q
        limits[mj_joint] = np.array([urdf.lowerPositionLimit[q], urdf.upperPositionLimit[q]])
    order = tuple(source.joints[n] for i, n in enumerate(urdf.names) if urdf.nqs[i] > 0 and n in source.joints)
    return sites, root_T_palm, limits, order


def _is_mirror(left: str, right: str) -> bool:
    """Whether hand ``left`` is hand ``right`` reflected (:mod:`typetele.robots.mirror`): same joints, mirrored tips."""
    a, b = load_hand(left), load_hand(right)
    if a.joint_names != b.joint_names or a.fingers != b.fingers:
        return False
    da, db = mujoco.MjData(a.model), mujoco.MjData(b.model)
    rng = np.random.default_rng(0)
    for _ in range(3):
        q = b.clip(rng.uniform(-1.0, 1.5, b.n_joints))
        da.qpos[:], db.qpos[:] = q, q
        mujoco.mj_kinematics(a.model, da)
        mujoco.mj_kinematics(b.model, db)
        if not np.allclose(da.site_xpos[a.tip_site_ids], db.site_xpos[b.tip_site_ids] @ REFLECTION, atol=1e-6):
            return False
    return True


def _load_config(name: str) -> Any:
    """dex-retargeting's :class:`RetargetingConfig` from its yml ``name``, its URDF found under the robot assets."""
    import yaml
    from dex_retargeting.retargeting_config import RetargetingConfig

    from typetele.robots import assets

    raw = yaml.safe_load(stock_config_path(name).read_text(encoding="utf-8"))["retargeting"]
    urdf = assets.asset_file("dex-urdf", *Path(raw["urdf_path"]).parts)
    return RetargetingConfig.from_dict(raw, override={"urdf_path": str(urdf)})


@functools.cache
def stock_retargeting(hand: str) -> StockRetargeting:
    """dex-retargeting's own config for registry hand ``hand``, placed on its MJCF model (cached)."""
    if hand not in STOCK_SOURCES:
        raise UnknownNameError("hand with a stock dex-retargeting config", hand, STOCK_SOURCES)
    source = STOCK_SOURCES[hand]
    geometry, geometry_hand = source, hand
    if source.mirror_of is not None:
        if not _is_mirror(hand, source.mirror_of):
            raise MappingError(f"{hand} is not {source.mirror_of} mirrored; its URDF <-> MJCF joint map is unknown")
        geometry, geometry_hand = STOCK_SOURCES[source.mirror_of], source.mirror_of
    config = _load_config(source.config)
    geometry_urdf = Path(_load_config(geometry.config).urdf_path)
    if config.type != "vector":
        raise MappingError(f"{source.config}: the baseline runs vector retargeting, the config says {config.type!r}")
    links = list(dict.fromkeys([*config.target_origin_link_names, *config.target_task_link_names]))
    sites, root_T_palm, limits, order = _urdf_links(geometry_hand, geometry, geometry_urdf, links)
    model = load_hand(hand)
    if source.mirror_of is not None:
        # points reflect as in robots.mirror; the operator frame of a left hand is the right's mirrored in its y
        sites = {k: (b, REFLECTION @ p) for k, (b, p) in sites.items()}
        root_T_palm = root_T_palm.copy()
        root_T_palm[:3, :3] = _HUMAN_MIRROR @ root_T_palm[:3, :3] @ REFLECTION
        root_T_palm[:3, 3] = _HUMAN_MIRROR @ root_T_palm[:3, 3]
    missing = set(model.joint_names) - set(limits)
    if missing:
        raise MappingError(f"{hand}: joints {sorted(missing)} are not in the URDF <-> MJCF joint map")
    return StockRetargeting(hand=hand, config=config, link_sites=sites,
                            limits=np.array([limits[j] for j in model.joint_names]), operator_T_palm=root_T_palm,
                            variables=order)


def palm_R_wrist(hand: HandModel) -> FloatArray:
    """(3, 3) rotation taking human wrist-frame vectors into ``hand``'s palm frame, as the stock config sees them."""
    return stock_retargeting(hand.name).palm_R_wrist


def human_rows(indices: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """MANO keypoint indices (0 the wrist, 4/8/12/16/20 the tips) -> rows of ``[wrist, 5 tips]`` (6, 3).

    A :class:`HandFrame` carries the wrist (its origin) and the five fingertips only.
    """
    index = np.asarray(indices)
    lookup = {0: 0, **{k: 1 + i for i, k in enumerate(MANO_TIP_ROWS)}}
    bad = sorted({int(i) for i in index.ravel()} - set(lookup))
    if bad:
        raise MappingError(f"the stock config asks for human keypoints {bad}; a hand frame has only the wrist (0) "
                           f"and the fingertips {list(MANO_TIP_ROWS)}")
    return np.vectorize(lookup.__getitem__)(index).astype(np.int64)


def _posed_in_operator_frame(xml: str, operator_T_palm: FloatArray) -> str:
    """The MJCF ``xml`` with its root bodies posed at ``operator_T_palm`` (4, 4), inside a fixed body at the origin.

    pinocchio's MJCF reader ignores the pose of a body at the top of the tree, so the
    hand's root goes one level down.
    """
    import xml.etree.ElementTree as ET

    root = ET.fromstring(xml)
    world = root.find("worldbody")
    if world is None:
        raise MappingError("the hand's MJCF has no <worldbody>")
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, operator_T_palm[:3, :3].flatten())
    frame = ET.Element("body", name="operator_frame")
    for body in world.findall("body"):
        if body.get("pos") or body.get("quat") or body.get("euler") or body.get("axisangle"):
            raise MappingError(f"the hand's root body {body.get('name')!r} is not at the model's origin")
        body.set("pos", " ".join(f"{v:.17g}" for v in operator_T_palm[:3, 3]))
        body.set("quat", " ".join(f"{v:.17g}" for v in quat))
        world.remove(body)
        frame.append(body)
    world.append(frame)
    return ET.tostring(root, encoding="unicode")


class _HandRetargeter:
    """dex-retargeting for one hand, on its MJCF model; targets in the hand model's joint order."""

    def __init__(self, hand: HandModel, tmp: Path) -> None:
        pin, optimizer, optimizer_utils, robot_wrapper, seq_retarget = _require_dex_retargeting()
        stock = stock_retargeting(hand.name)
        config = stock.config
        spec = build_hand_spec(hand.name)
        taken = {b.name for b in spec.bodies} | {s.name for s in spec.sites}
        for link, (body, pos) in stock.link_sites.items():
            if link in taken:
                raise MappingError(f"{hand.name}: the stock link {link!r} clashes with a name of the MJCF model")
            spec.body(body).add_body(name=link, pos=pos)  # a frame (pinocchio drops sites on a fixed root)
        xml = tmp / f"{hand.name}.xml"
        xml.write_text(_posed_in_operator_frame(spec.to_xml(), stock.operator_T_palm), encoding="utf-8")
        model = pin.buildModelFromMJCF(str(xml))
        pin_names = [n for i, n in enumerate(model.names) if model.nqs[i] > 0]
        urdf_limits = stock.limits[[hand.joint_index(n) for n in pin_names]]

        class MJCFRobot(robot_wrapper.RobotWrapper):  # type: ignore[misc, name-defined]
            """dex-retargeting's robot wrapper on the MJCF model, with the stock URDF's joint limits."""

            def __init__(self, pin_model: Any) -> None:
                self.model = pin_model
                self.data = pin_model.createData()
                self.q0 = pin.neutral(pin_model)

            @property
            def joint_limits(self) -> FloatArray:
                return urdf_limits

            def get_link_index(self, name: str) -> int:
                index = self.model.getFrameId(name)
                if index >= self.model.nframes:
                    raise MappingError(f"{hand.name}: no frame {name!r} in the pinocchio model")
                return int(index)

        robot = MJCFRobot(model)
        self.rows = human_rows(config.target_link_human_indices)
        opt = optimizer.VectorOptimizer(
            robot,
            list(stock.variables),
            target_origin_link_names=list(config.target_origin_link_names),
            target_task_link_names=list(config.target_task_link_names),
            target_link_human_indices=config.target_link_human_indices,
            scaling=config.scaling_factor,
            huber_delta=config.huber_delta,
            norm_delta=config.normal_delta,
        )
        self._alpha = config.low_pass_alpha
        self._filter_cls = optimizer_utils.LPFilter
        self.retargeting = seq_retarget.SeqRetargeting(
            opt, has_joint_limits=config.has_joint_limits, lp_filter=self._filter_cls(self._alpha))
        self._to_model = np.array([pin_names.index(n) for n in hand.joint_names])
        self._hand = hand
        self._fixed = np.array([], dtype=np.float32)

    def vectors(self, tips: FloatArray) -> FloatArray:
        """(n_vectors, 3) m the stock config's human vectors in the operator frame, from (5, 3) m wrist-frame tips."""
        points = np.vstack([np.zeros((1, 3)), tips]) @ OPERATOR_R_WRIST.T
        return points[self.rows[1]] - points[self.rows[0]]

    def __call__(self, tips: FloatArray) -> FloatArray:
        """(n_joints,) rad from (5, 3) m wrist-frame fingertips."""
        q = self.retargeting.retarget(self.vectors(tips), fixed_qpos=self._fixed)
        return self._hand.clip(np.asarray(q, dtype=np.float64)[self._to_model])

    def reset(self) -> None:
        self.retargeting.reset()
        self.retargeting.filter = self._filter_cls(self._alpha)


class VectorRetargetingMapper(MappedHands):
    """The dex-retargeting baseline behind :class:`~typetele.mapping.base.HandMapper`.

    Each hand runs its stock dex-retargeting config (:func:`stock_retargeting`). Types
    do not exist for it: ``set_type`` only records the id. A missing hand holds its
    last targets.
    """

    name = "dex_retargeting"

    def __init__(self, *, hands: Mapping[str, str] | None = None) -> None:
        super().__init__(dict(hands or DEFAULT_HANDS))
        with tempfile.TemporaryDirectory(prefix="typetele-retarget-") as tmp:
            self._retargeters = {s: _HandRetargeter(m, Path(tmp)) for s, m in self._models.items()}
        self._last = {s: self._start(s) for s in self._models}
        self.type_id: str | None = None

    def _start(self, side: str) -> FloatArray:
        """Where dex-retargeting starts: the middle of the stock joint limits, clipped to the model's."""
        return self._models[side].clip(stock_retargeting(self._models[side].name).limits.mean(axis=1))

    def set_type(self, type_id: str) -> None:
        self.type_id = type_id

    def reset(self) -> None:
        for side, retargeter in self._retargeters.items():
            retargeter.reset()
            self._last[side] = self._start(side)

    def map(self, frame: HandFrame) -> JointTargets:
        for side, retargeter in self._retargeters.items():
            i = side_index(side)
            if frame.valid[i] and np.all(np.isfinite(frame.tips[i])):
                self._last[side] = retargeter(frame.tips[i])
        q = np.concatenate([self._last[s] for s in self._models])
        return JointTargets(q, self._slices, None, frame.timestamp)
