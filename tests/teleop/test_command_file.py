"""Command files: ``SECONDS TEXT`` lines, their errors, and handing them out on time."""

from __future__ import annotations

import pytest

from typetele.teleop.command_file import CommandFileError, CommandSchedule, parse_command_lines, read_command_file


def test_lines_are_sorted_by_time_and_comments_skipped(tmp_path):
    path = tmp_path / "cmds.txt"
    path.write_text("# a session\n\n5   next step\n1.5 switch right to tip pinch\n1.5 start recording\n"
                    "20 stop\n", encoding="utf-8")
    commands = read_command_file(path)
    assert [(c.at, c.text, c.line) for c in commands] == [
        (1.5, "switch right to tip pinch", 4), (1.5, "start recording", 5), (5.0, "next step", 3), (20.0, "stop", 6)]


@pytest.mark.parametrize("line, problem", [
    ("soon next step", "is not a number"),
    ("-1 next step", ">= 0"),
    ("nan next step", "finite"),
    ("3.0", "no command"),
])
def test_bad_lines_name_the_file_and_line(line, problem):
    with pytest.raises(CommandFileError, match=problem) as info:
        parse_command_lines(["1 next step", line], "cmds.txt")
    assert str(info.value).startswith("cmds.txt:2:")


def test_a_missing_file_is_one_clear_error(tmp_path):
    with pytest.raises(CommandFileError, match="does not exist"):
        read_command_file(tmp_path / "nope.txt")


def test_the_schedule_hands_out_each_command_once_when_due():
    schedule = CommandSchedule(parse_command_lines(["0 a", "1 b", "1 c", "2.5 d"]))
    assert [c.text for c in schedule.due(0.0)] == ["a"]
    assert schedule.due(0.5) == []
    assert [c.text for c in schedule.due(2.0)] == ["b", "c"]
    assert [c.text for c in schedule.due(10.0)] == ["d"]
    assert schedule.due(11.0) == [] and schedule.remaining == 0
