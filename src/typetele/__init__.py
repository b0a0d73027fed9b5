"""TypeTele: type-guided dexterous teleoperation.

`import typetele` stays cheap: MuJoCo, torch and device SDKs are imported by the
modules that need them.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
