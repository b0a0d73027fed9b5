"""Watching a session: the operator console in the browser (viser behind a token gate) and MuJoCo's own viewer.

Heavy modules (viser, MuJoCo's viewer) load on demand."""
