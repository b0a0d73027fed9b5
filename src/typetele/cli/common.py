"""Helpers shared by CLI modules: error reporting, argument checks and JSON output.

Bad arguments are refused while the command line is parsed (option callbacks), before any
command imports a model, with one line on stderr and exit code 2.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import typer
from rich.console import Console
from rich.text import Text
from typer.core import TyperGroup

from typetele.errors import TypeteleError

console = Console()
err_console = Console(stderr=True)


def print_error(message: str, *, label: str = "error", style: str = "bold red") -> None:
    """``label: message`` on one stderr line; the message is printed literally (no rich markup)."""
    line = Text(f"{label}:", style=style)
    line.append(" " + " ".join(str(message).splitlines()))
    err_console.print(line, highlight=False, soft_wrap=True, emoji=False)


def print_warning(message: str) -> None:
    """``warning: message`` on one stderr line, printed literally."""
    print_error(message, label="warning", style="yellow")


@contextmanager
def user_errors() -> Iterator[None]:
    """Turn a :class:`TypeteleError` into a red one-line message and exit code 2."""
    try:
        yield
    except TypeteleError as exc:
        print_error(str(exc))
        raise typer.Exit(code=2) from exc


# typer may vendor its own copy of click: take its exception classes from what it raises
_CLICK_EXCEPTION: type[Exception] = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "ClickException")


class OneLineErrorGroup(TyperGroup):
    """A command group whose usage errors (a bad option value, a missing argument) print one line.

    Click would print the usage, a hint and a boxed message; this prints ``error: <message>``
    and exits with the same code (2).
    """

    def make_context(self, *args: Any, **kwargs: Any) -> Any:
        with _one_line_usage_errors():
            return super().make_context(*args, **kwargs)

    def invoke(self, ctx: Any) -> Any:
        with _one_line_usage_errors():
            return super().invoke(ctx)


@contextmanager
def _one_line_usage_errors() -> Iterator[None]:
    try:
        yield
    except _CLICK_EXCEPTION as exc:
        if type(exc).__name__ == "NoArgsIsHelpError":  # `typetele library` alone: the help, as before
            raise
        print_error(exc.format_message())  # type: ignore[attr-defined]
        raise typer.Exit(exc.exit_code) from exc  # type: ignore[attr-defined]


def make_app(**kwargs: Any) -> typer.Typer:
    """A :class:`typer.Typer` with one-line usage errors (see :class:`OneLineErrorGroup`)."""
    return typer.Typer(cls=OneLineErrorGroup, no_args_is_help=True, **kwargs)


def print_json(payload: Any) -> None:
    """One JSON document on stdout, on its own last line."""
    typer.echo(json.dumps(payload, ensure_ascii=False))


def wrap_errors(function: Callable[..., Any]) -> Callable[..., Any]:
    """Decorator form of :func:`user_errors`."""
    import functools

    @functools.wraps(function)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with user_errors():
            return function(*args, **kwargs)

    return wrapper


# --------------------------------------------------------------------------- argument checks


def number_in(
    low: float | None = None, high: float | None = None, *, low_open: bool = False
) -> Callable[[Any], Any]:
    """An option callback that accepts a finite number in ``[low, high]`` (``(low, high]`` if
    ``low_open``) and ``None`` (an unset optional option)."""
    bounds = []
    if low is not None:
        bounds.append(f"{'>' if low_open else '>='} {low:g}")
    if high is not None:
        bounds.append(f"<= {high:g}")
    valid = "a finite number" + (f" {' and '.join(bounds)}" if bounds else "")

    def check(value: Any) -> Any:
        if value is None:
            return value
        try:
            inside = math.isfinite(value)
        except OverflowError:  # an integer too large for a float
            inside = False
        if inside and low is not None:
            inside = value > low if low_open else value >= low
        if inside and high is not None:
            inside = value <= high
        if not inside:
            raise typer.BadParameter(f"{value!r} is out of range; valid: {valid}")
        return value

    return check


positive = number_in(0.0, low_open=True)
non_negative = number_in(0.0)
port_number = number_in(1, 65535)


def _nearest_existing(path: Path) -> Path:
    for candidate in (path, *path.parents):
        if candidate.exists():
            return candidate
    return Path(".")


def folder_path(value: Path | None) -> Path | None:
    """Option callback: a folder that exists or can be made (not an existing file)."""
    if value is not None:
        existing = _nearest_existing(value)
        if not existing.is_dir():
            raise typer.BadParameter(f"{existing} is a file; valid: a folder (existing, or one to create)")
    return value


def file_path(value: Path | None) -> Path | None:
    """Option callback: a file to write (not an existing folder; its parents not files)."""
    if value is not None:
        if value.is_dir():
            raise typer.BadParameter(f"{value} is a folder; valid: the path of a file to write")
        existing = _nearest_existing(value.parent)
        if not existing.is_dir():
            raise typer.BadParameter(f"{existing} is a file; valid: a path inside a folder")
    return value


MAX_SEEDS = 100_000
_SEED_ITEM = re.compile(r"^(\d+)(?:-(\d+))?$")


def parse_seeds(text: str) -> list[int]:
    """Seeds from ``"0,1,2"``, ``"0-9"`` or a mix (``"0-4,10"``); non-negative, at least one.

    Raises:
        TypeteleError: an empty, malformed, descending or too long list (the text named).
    """
    valid = "comma-separated seeds >= 0 or ranges, e.g. 0,1,2 or 0-9"
    seeds: list[int] = []
    items = [item.strip() for item in text.split(",")]
    if not text.strip():
        raise TypeteleError(f"{text!r} names no seed; valid: {valid}")
    for item in items:
        match = _SEED_ITEM.match(item)
        if not match or len(item) > 24:
            raise TypeteleError(f"{item!r} in {text!r} is not a seed or a range; valid: {valid}")
        first = int(match.group(1))
        last = int(match.group(2)) if match.group(2) is not None else first
        if last < first:
            raise TypeteleError(f"the range {item!r} in {text!r} runs backwards; valid: {valid}")
        if len(seeds) + last - first + 1 > MAX_SEEDS:
            raise TypeteleError(f"{text!r} names more than {MAX_SEEDS} seeds; valid: {valid}")
        seeds.extend(range(first, last + 1))
    return seeds


def seeds_option(value: str) -> str:
    """Option callback: ``value`` must parse with :func:`parse_seeds`."""
    try:
        parse_seeds(value)
    except TypeteleError as exc:
        raise typer.BadParameter(str(exc)) from None
    return value


def known_hand(value: str | None) -> str | None:
    """Option callback: a registered hand model name (``leap_right``...)."""
    if value is not None:
        from typetele.errors import UnknownNameError
        from typetele.robots.hands import HANDS

        if value not in HANDS:
            raise typer.BadParameter(str(UnknownNameError("hand", value, HANDS)))
    return value


def one_of(*valid: str) -> Callable[[str], str]:
    """Option callback: ``value`` must be one of ``valid``."""

    def check(value: str) -> str:
        if value not in valid:
            raise typer.BadParameter(f"{value!r} is not one of {', '.join(valid)}")
        return value

    return check


def check_options(*checks: tuple[str, Any, Callable[[Any], Any]]) -> None:
    """Run option callbacks from a command body: ``("--port", port, port_number), ...``.

    For commands whose options cannot carry a ``callback=``; a failure reads like a parse error.
    """
    for name, value, check in checks:
        try:
            check(value)
        except typer.BadParameter as exc:
            raise typer.BadParameter(exc.message, param_hint=f"'{name}'") from None


def read_text_file(path: Path, what: str) -> str:
    """The UTF-8 text of ``path``; an unreadable or non-UTF-8 file raises one clear :class:`TypeteleError`."""
    from typetele.library.bounded_json import JSONInputError, decode_utf8

    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise TypeteleError(f"cannot read {what} {path}: {exc.strerror or exc}; valid: a readable text file") from None
    try:
        return decode_utf8(raw)
    except JSONInputError as exc:
        raise TypeteleError(f"{what} {path}: {exc.problem}") from None
