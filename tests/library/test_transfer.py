"""`library transfer`: postures for Allegro, Shadow and Inspire derived from the LEAP design."""

from __future__ import annotations

import json
import shutil
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from typer.testing import CliRunner

from typetele.cli.main import app
from typetele.library import TypeLibrary
from typetele.library.checks import check_postures
from typetele.library.library import BUILTIN_DIR
from typetele.library.transfer import (
    TRANSFER_HANDS,
    HandTransfer,
    ReducedFingertipIK,
    joint_coupling,
    knuckle_frame,
    open_posture,
    transfer_type,
)
from typetele.robots import assets
from typetele.robots.hands import load_hand

runner = CliRunner()
SHIPPED = ("allegro_right", "allegro_left", "shadow_right", "shadow_left", "inspire_right", "inspire_left")


@pytest.fixture(scope="module")
def library() -> TypeLibrary:
    return TypeLibrary.load([])


def test_every_non_leap_hand_of_the_registry_is_a_transfer_target() -> None:
    assert set(SHIPPED) <= set(TRANSFER_HANDS)
    assert not any(h.startswith("leap_") for h in TRANSFER_HANDS)


@pytest.mark.parametrize("side", ["right", "left"])
def test_inspire_coupling_is_the_urdf_mimic_table(side: str) -> None:
    """The followers and their multipliers are read from the vendor's URDF, not from our model."""
    hand = load_hand(f"inspire_{side}")
    root = ET.parse(assets.asset_file("dex-urdf", "inspire_hand", f"inspire_hand_{side}.urdf")).getroot()
    mimics = {}
    for joint in root.iter("joint"):
        mimic = joint.find("mimic")
        if mimic is not None and joint.get("name") in hand.joint_names:
            mimics[joint.get("name")] = (
                mimic.get("joint"),
                float(mimic.get("offset", 0.0)),
                float(mimic.get("multiplier", 1.0)),
            )
    coupling = joint_coupling(hand)
    got = {
        hand.joint_names[f]: (hand.joint_names[leader], offset, multiplier)
        for f, (leader, offset, multiplier) in coupling.followers.items()
    }
    assert got.keys() == mimics.keys() and len(got) == 6
    for name, (leader, offset, multiplier) in mimics.items():
        assert got[name][0] == leader
        assert got[name][1] == pytest.approx(offset, abs=1e-6)
        assert got[name][2] == pytest.approx(multiplier, abs=1e-6)
    assert len(coupling.free) == hand.n_joints - 6


def test_shadow_wrist_is_locked_and_allegro_has_every_joint_free() -> None:
    shadow = joint_coupling(load_hand("shadow_right"))
    names = [load_hand("shadow_right").joint_names[j] for j in shadow.free]
    assert not any("WRJ" in n for n in names) and len(names) == 22
    assert len(joint_coupling(load_hand("allegro_right")).free) == 16


@pytest.mark.parametrize("hand_name", ["allegro_right", "shadow_left", "inspire_right"])
def test_reduced_ik_reaches_fingertips_of_a_random_reachable_posture(hand_name: str) -> None:
    hand = load_hand(hand_name)
    coupling = joint_coupling(hand)
    ik = ReducedFingertipIK(hand)
    rng = np.random.default_rng(3)
    low, high = coupling.u_limits[:, 0], coupling.u_limits[:, 1]
    for _ in range(3):
        q_true = coupling.joints(low + rng.uniform(0.2, 0.6, len(low)) * (high - low))
        targets = ik.tips(q_true)
        q = ik.solve(targets, open_posture(hand))
        assert np.abs(ik.tips(q) - targets).max() < 1e-3
        assert np.all(q >= hand.joint_limits[:, 0] - 1e-9) and np.all(q <= hand.joint_limits[:, 1] + 1e-9)


def test_knuckle_frames_put_fingers_along_x_and_index_along_plus_y() -> None:
    for name in ("leap_right", "allegro_left", "shadow_right", "inspire_left"):
        hand = load_hand(name)
        frame = knuckle_frame(hand)
        local = (frame.knuckles["index"] - frame.origin) @ frame.rotation
        assert local[1] > 0.01, name
        assert np.allclose(frame.rotation.T @ frame.rotation, np.eye(3), atol=1e-9)
        assert 0.05 < frame.finger_length < 0.2


@pytest.mark.parametrize("hand_name", SHIPPED)
def test_shipped_postures_cover_every_type_within_limits_and_free_of_self_collision(
    library: TypeLibrary, hand_name: str
) -> None:
    hand = load_hand(hand_name)
    coupling = joint_coupling(hand)
    assert len(library) == 30
    for kind in library:
        assert hand_name in kind.hands, kind.id
        for role in kind.roles:
            v = library.vectors(kind.id, hand_name, role)  # also checks names and limits
            for q in (v.stretch, v.contract):
                assert np.all(q >= hand.joint_limits[:, 0]) and np.all(q <= hand.joint_limits[:, 1])
                for follower, (leader, offset, multiplier) in coupling.followers.items():
                    assert q[follower] == pytest.approx(offset + multiplier * q[leader], abs=1e-3)
            report = check_postures(hand_name, v.stretch, v.contract, (), kind.roles[role].finger_roles)
            assert not report.self_collisions, (kind.id, role, report.self_collisions[:1])


def test_shipped_postures_are_what_the_transfer_computes(library: TypeLibrary) -> None:
    """The stored angles are generated by the transfer, not typed in (here two types it alone made; a posture
    that still failed a test was refined afterwards by `library refine`, a seeded search of its own)."""
    for hand_name in ("allegro_right", "inspire_left"):
        transfer = HandTransfer(hand_name)
        for type_id in ("soft_object_grasp", "three_finger_wrap_grasp"):
            (result,) = transfer_type(library.get(type_id), transfer, library.vectors)
            stored = library.vectors(type_id, hand_name)
            assert np.abs(stored.contract - result.contract.q).max() < 2e-3
            assert np.abs(stored.stretch - result.stretch.q).max() < 2e-3


def test_power_sphere_holds_its_ball_with_the_thumb_opposing_on_every_hand(library: TypeLibrary) -> None:
    """What the grasp is for: the shipped contract holds the ball whatever gravity does, the thumb on it."""
    from typetele.library.hold_test import hold_tests_of_role

    kind = library.get("power_sphere_grasp")
    for hand_name in SHIPPED:
        (held,) = hold_tests_of_role(kind, "hand", hand_name, library.vectors)
        assert held.ok, (hand_name, held.problems)
        fingers = held.touching["ball"]
        assert "thumb" in fingers and len([f for f in fingers if f not in ("thumb", "palm")]) >= 1, (hand_name, fingers)


def test_ik_residuals_are_small_for_most_postures(library: TypeLibrary) -> None:
    """Most transferred fingertips land on their targets; unreachable ones are reported, not hidden."""
    transfer = HandTransfer("allegro_right")
    residuals = []
    for kind in list(library)[:8]:
        for result in transfer_type(kind, transfer, library.vectors, fit=False):  # the IK's own residuals
            residuals += list(result.contract.residuals.values())
    assert np.median(residuals) < 0.002
    assert max(residuals) < 0.1


def test_library_list_json_lists_every_hand() -> None:
    result = runner.invoke(app, ["library", "list", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    for entry in data["types"]:
        assert {"leap_right", "leap_left", *SHIPPED} <= set(entry["hands"]), entry["id"]


def test_transfer_command_writes_postures_into_a_copy(tmp_path) -> None:
    for name in ("tip_pinch", "power_sphere_grasp"):
        data = json.loads((BUILTIN_DIR / f"{name}.json").read_text())
        for role in data["roles"].values():
            role["postures"] = {h: p for h, p in role["postures"].items() if h.startswith("leap_")}
        (tmp_path / f"{name}.json").write_text(json.dumps(data))
    result = runner.invoke(app, ["library", "transfer", "--to", "allegro", "--dir", str(tmp_path), "--json",
                                 "--refine-iterations", "2"])  # the search itself: tests/library/test_refine.py
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)  # progress goes to stderr
    assert report["hands"] == ["allegro_right", "allegro_left"]
    assert {r["type"] for r in report["roles"]} == {"tip_pinch", "power_sphere_grasp"}
    assert all(r["written"] and not r["self_collisions"] for r in report["roles"])
    for row in report["roles"]:  # each role was judged by its tests and fitted, never made worse
        assert row["fit"]["candidate"] and row["fit"]["tried"] >= 1
        assert len(row["fit"]["problems"]) <= len(row["fit"]["problems_before"])
    assert "test problems" in result.stderr
    written = TypeLibrary.load([tmp_path], include_builtin=False)
    assert set(written.get("tip_pinch").hands) == {"leap_right", "leap_left", "allegro_right", "allegro_left"}


def test_transfer_command_without_the_fit_writes_the_geometric_postures(tmp_path, library: TypeLibrary) -> None:
    shutil.copy(BUILTIN_DIR / "tip_pinch.json", tmp_path)
    result = runner.invoke(app, ["library", "transfer", "--to", "inspire_left", "--dir", str(tmp_path), "--json",
                                 "--no-fit"])
    assert result.exit_code == 0, result.output
    (row,) = json.loads(result.stdout)["roles"]
    assert row["fit"] is None
    (geometric,) = transfer_type(library.get("tip_pinch"), HandTransfer("inspire_left"), library.vectors, fit=False)
    written = TypeLibrary.load([tmp_path], include_builtin=False).vectors("tip_pinch", "inspire_left")
    assert np.abs(written.contract - geometric.contract.q).max() < 2e-4


def test_transfer_command_refuses_an_unknown_hand(tmp_path) -> None:
    shutil.copy(BUILTIN_DIR / "tip_pinch.json", tmp_path)
    result = runner.invoke(app, ["library", "transfer", "--to", "robotiq", "--dir", str(tmp_path)])
    assert result.exit_code != 0
    assert "robotiq" in result.output and "allegro" in result.output
