"""Exports of recorded datasets to other projects' formats (LeRobot v3.0)."""
