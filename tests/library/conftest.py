"""Shared fixtures of the library tests."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from typetele.library import TypeLibrary
from typetele.library.library import BUILTIN_DIR


@pytest.fixture(scope="session")
def library() -> TypeLibrary:
    return TypeLibrary.load([])


@pytest.fixture
def type_data() -> dict:
    """A fresh copy of a built-in type's JSON (tip pinch)."""
    return json.loads((BUILTIN_DIR / "tip_pinch.json").read_text())


def write_type(directory: Path, data: dict, name: str | None = None) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{name or data['id']}.json"
    path.write_text(json.dumps(data))
    return path
