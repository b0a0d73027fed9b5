from __future__ import annotations

import pytest

from typetele.errors import UnknownNameError
from typetele.retrieval.names import NameResolver


@pytest.fixture(scope="module")
def resolver(library):
    return NameResolver(library)


@pytest.mark.parametrize(
    "text, expected",
    [
        ("Thick Cylinder Grasp (for squeezing the sauce bottle)", "thick_cylinder_grasp"),
        ("Three-Finger Load-Bearing Wrap Grasp (continue holding the pan)", "three_finger_load_bearing_wrap"),
        ("Three-Finger Wrap Grasp (for using the spatula)", "three_finger_wrap_grasp"),
        ("three_finger_wrap_grasp", "three_finger_wrap_grasp"),
        ("THICK CYLINDER", "thick_cylinder_grasp"),
        ("**Tip Pinch**", "tip_pinch"),
        ("Curved Handle Grasp - for the pitcher", "curved_handle_grasp"),
        ("tip pinch grasp to pick up the needle", "tip_pinch"),
        ("Wide-Span Edge Grasp", "wide_span_grasp"),
        ("hold and twist", "hold_and_twist"),
        ("Scissor Grasp", "scissors_grasp"),
    ],
)
def test_names_resolve_tolerantly(resolver, text, expected):
    assert resolver.resolve(text) == expected


@pytest.mark.parametrize("text", ["None", "none (idle)", "N/A", "-", "idle", "No type"])
def test_no_type(resolver, text):
    assert resolver.resolve(text) is None


def test_unknown_name_raises_with_valid_ids(resolver):
    with pytest.raises(UnknownNameError) as info:
        resolver.resolve("Quantum Banana Grip")
    assert "tip_pinch" in str(info.value)
