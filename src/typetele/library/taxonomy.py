"""The taxonomy of dexterous manipulation types.

single-hand -> grasp -> {robot-exclusive, general}; single-hand -> non-grasp;
bimanual -> {symmetric, asymmetric}. A type's ``category`` is one leaf.
"""

from __future__ import annotations

from typing import Literal

Category = Literal["robot_exclusive_grasp", "general_grasp", "non_grasp", "bimanual_symmetric", "bimanual_asymmetric"]
CATEGORIES: tuple[Category, ...] = (
    "robot_exclusive_grasp",
    "general_grasp",
    "non_grasp",
    "bimanual_symmetric",
    "bimanual_asymmetric",
)
BIMANUAL_CATEGORIES: frozenset[str] = frozenset({"bimanual_symmetric", "bimanual_asymmetric"})

# leaf category -> its path from the root, for display and for retrieval
TAXONOMY_PATH: dict[str, tuple[str, ...]] = {
    "robot_exclusive_grasp": ("single-hand", "grasp", "robot-exclusive"),
    "general_grasp": ("single-hand", "grasp", "general"),
    "non_grasp": ("single-hand", "non-grasp"),
    "bimanual_symmetric": ("bimanual", "symmetric"),
    "bimanual_asymmetric": ("bimanual", "asymmetric"),
}

CATEGORY_TITLES: dict[str, str] = {
    "robot_exclusive_grasp": "Robot-exclusive grasp",
    "general_grasp": "General grasp",
    "non_grasp": "Non-grasp",
    "bimanual_symmetric": "Bimanual symmetric",
    "bimanual_asymmetric": "Bimanual asymmetric",
}


def is_bimanual(category: str) -> bool:
    """Whether ``category`` is one of the two bimanual leaves."""
    return category in BIMANUAL_CATEGORIES
