"""The simulated bimanual robot: the MuJoCo world, its devices, and the paper's tasks.

Importing this package selects headless EGL rendering (``MUJOCO_GL=egl``) unless
the environment already chose a backend; MuJoCo reads it when first imported.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
