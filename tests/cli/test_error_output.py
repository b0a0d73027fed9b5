"""The CLI prints error and warning messages literally: text in brackets is not rich markup."""

from __future__ import annotations

from typer.testing import CliRunner

from typetele.cli.main import app

runner = CliRunner()


def test_an_error_message_with_brackets_keeps_them() -> None:
    result = runner.invoke(app, ["library", "show", "[x, y, z]"])
    assert result.exit_code == 2
    assert "'[x, y, z]'" in result.output
    assert len(result.output.strip().splitlines()) == 1


def test_markup_like_text_in_a_message_is_printed_as_is(capsys) -> None:
    from typetele.cli.common import print_error, print_warning

    print_error("expected [x, y, z] in [bold]metres[/bold] :smile: [/]")
    print_warning("object [red]cup[/] not seen")
    err = capsys.readouterr().err
    assert "error: expected [x, y, z] in [bold]metres[/bold] :smile: [/]\n" in err
    assert "warning: object [red]cup[/] not seen\n" in err


def test_a_multi_line_message_is_printed_on_one_line(capsys) -> None:
    from typetele.cli.common import print_error

    print_error("first\nsecond")
    assert capsys.readouterr().err == "error: first second\n"
