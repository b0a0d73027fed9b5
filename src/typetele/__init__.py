"""TypeTele: type-guided dexterous teleoperation.

`import typetele` stays cheap: MuJoCo, torch and device SDKs are imported by the
modules that need them.
"""

from __future__ import annotations

import os as _os

# Offscreen rendering on a machine without a display: MuJoCo reads this when imported.
if "MUJOCO_GL" not in _os.environ and not _os.environ.get("DISPLAY"):
    _os.environ["MUJOCO_GL"] = "egl"

__version__ = "0.1.0"

__all__ = ["__version__"]
