"""MuJoCo's own interactive window on a live session (``typetele teleop --viewer``), for a local desktop.

:class:`PassiveViewer` opens ``mujoco.viewer.launch_passive`` on the simulation; the
session loop calls :meth:`PassiveViewer.sync` about 30 times a second, which copies
the state into the window under the simulation's lock. Closing the window ends the
session. Without a display this fails at once with a clear message (see
:func:`typetele.teleop.live.check_display`).
"""

from __future__ import annotations

from typing import Any

from typetele.errors import TypeteleError


class PassiveViewer:
    """A MuJoCo viewer window following a :class:`~typetele.teleop.live_sim.LiveSim`."""

    def __init__(self, live: Any) -> None:
        from typetele.teleop.live import check_display

        check_display()
        try:
            import mujoco.viewer
        except Exception as exc:  # GLFW missing or broken
            raise TypeteleError(f"MuJoCo's viewer cannot start: {exc}") from exc
        self.live = live
        try:
            self.handle = mujoco.viewer.launch_passive(live.model, live.data, show_left_ui=False,
                                                       show_right_ui=False)
        except Exception as exc:
            raise TypeteleError(f"MuJoCo's viewer window cannot open: {exc}") from exc

    def sync(self) -> bool:
        """Show the current state; ``False`` once the window has been closed."""
        if not self.handle.is_running():
            return False
        with self.live.lock:
            self.handle.sync()
        return True

    def close(self) -> None:
        self.handle.close()
