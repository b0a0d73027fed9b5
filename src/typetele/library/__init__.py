"""The dexterous manipulation type library."""

from __future__ import annotations

from typetele.library.library import LIBRARY_VERSION, PostureVectors, TypeLibrary, load_type_file
from typetele.library.schema import Attributes, ManipulationType, Posture, RepresentativeObject, Role, parse_type
from typetele.library.taxonomy import CATEGORIES, TAXONOMY_PATH, is_bimanual

__all__ = [
    "CATEGORIES",
    "LIBRARY_VERSION",
    "TAXONOMY_PATH",
    "Attributes",
    "ManipulationType",
    "Posture",
    "PostureVectors",
    "RepresentativeObject",
    "Role",
    "TypeLibrary",
    "is_bimanual",
    "load_type_file",
    "parse_type",
]
