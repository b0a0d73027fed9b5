"""Where robot model files come from.

Menagerie models (LEAP, Allegro, Shadow, Kinova Gen3) are resolved by the
`mujoco-menagerie` package: offline from the folder named by ``MENAGERIE_ROOT``,
online by downloading. Models outside the menagerie (the Inspire hand, and the
URDF hands that ``dex-retargeting`` uses) come from ``TYPETELE_ROBOT_ASSETS``.

The set-up script records both variables in ``<venv>/etc/typetele/robots.env``
when it finds the offline mirror, so the CLI works without exporting anything.
An exported variable always wins over that file.
"""

from __future__ import annotations

import functools
import os
import sys
from pathlib import Path

from typetele.errors import ModelFileError

ENV_MENAGERIE = "MENAGERIE_ROOT"
ENV_ASSETS = "TYPETELE_ROBOT_ASSETS"
_RECORDED_ENV = Path(sys.prefix) / "etc" / "typetele" / "robots.env"


@functools.cache
def _recorded_settings() -> dict[str, str]:
    """KEY=VALUE pairs written by the set-up script (empty when absent)."""
    if not _RECORDED_ENV.is_file():
        return {}
    settings: dict[str, str] = {}
    for line in _RECORDED_ENV.read_text().splitlines():
        key, sep, value = line.strip().partition("=")
        if sep and key and not key.startswith("#"):
            settings[key] = value
    return settings


def setting(name: str) -> str | None:
    """The value of a robot-asset setting: the environment first, then the set-up's file."""
    return os.environ.get(name) or _recorded_settings().get(name)


def _hint() -> str:
    return (
        f"Set {ENV_MENAGERIE} to a local mujoco-menagerie folder (or let the "
        f"mujoco-menagerie package download it), and {ENV_ASSETS} to the folder "
        "holding dex-urdf/ (Inspire and URDF hands)."
    )


def menagerie_file(robot: str, filename: str) -> Path:
    """Path of ``filename`` inside the menagerie model folder ``robot``.

    Raises:
        ModelFileError: naming the file looked for and both environment variables.
    """
    root = setting(ENV_MENAGERIE)
    if root:
        path = Path(root) / robot / filename
    else:
        try:
            import mujoco_menagerie

            path = mujoco_menagerie.get(robot).path(progress=None) / filename
        except Exception as exc:  # download refused, no network, unknown name
            raise ModelFileError(f"could not obtain menagerie model {robot!r} ({filename}): {exc}. {_hint()}") from exc
    if not path.is_file():
        raise ModelFileError(f"robot model file not found: {path}. {_hint()}")
    return path


def menagerie_has(robot: str, filename: str) -> bool:
    """Whether the menagerie model folder ``robot`` holds ``filename`` (no error)."""
    try:
        menagerie_file(robot, filename)
    except ModelFileError:
        return False
    return True


def asset_file(*parts: str) -> Path:
    """Path of a file under ``TYPETELE_ROBOT_ASSETS`` (e.g. ``dex-urdf/leap_hand/x.urdf``)."""
    root = setting(ENV_ASSETS)
    if not root:
        raise ModelFileError(f"{ENV_ASSETS} is not set; looked for {'/'.join(parts)}. {_hint()}")
    path = Path(root).joinpath(*parts)
    if not path.is_file():
        raise ModelFileError(f"robot model file not found: {path}. {_hint()}")
    return path
