"""Shared fixtures: the real library and one offline retriever per session (the model loads once)."""

from __future__ import annotations

import pytest

from typetele.library import TypeLibrary

PAPER_ANSWER = """The task is divided into 3 steps:
Step 1: Pick up the pan with the pancake using the right hand, and hold and squeeze the tomato sauce bottle \
using the left hand to apply sauce.
Step 2: Keep holding the pan with the right hand, and use a spatula with the left hand to transfer the pancake \
into the bowl.
Step 3: Hold the water pitcher with the left hand and the cup with the right hand, then pour water into the cup.
The types in each step are:
Step 1:
Left type: Thick Cylinder Grasp (for squeezing the sauce bottle)
Right type: Three-Finger Load-Bearing Wrap Grasp (for lifting the pan by the handle)
Step 2:
Left type: Three-Finger Wrap Grasp (for using the spatula)
Right type: Three-Finger Load-Bearing Wrap Grasp (continue holding the pan)
Step 3:
Left type: Curved Handle Grasp (for holding the pitcher)
Right type: Thick Cylinder Grasp (for holding the glass)
"""
PAPER_IDS = [
    ("thick_cylinder_grasp", "three_finger_load_bearing_wrap"),
    ("three_finger_wrap_grasp", "three_finger_load_bearing_wrap"),
    ("curved_handle_grasp", "thick_cylinder_grasp"),
]


@pytest.fixture(scope="session")
def paper_answer() -> str:
    """The GPT-4o answer published in the paper's supplement."""
    return PAPER_ANSWER


@pytest.fixture(scope="session")
def paper_ids() -> list[tuple[str, str]]:
    """The ids its type names stand for, per step (left, right)."""
    return PAPER_IDS


@pytest.fixture(scope="session")
def library() -> TypeLibrary:
    return TypeLibrary.load([])


@pytest.fixture(scope="session")
def offline(library):
    from typetele.retrieval.offline import OfflineRetriever

    return OfflineRetriever(library).load()
