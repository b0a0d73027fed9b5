"""Helpers shared by CLI modules: error reporting and JSON output."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import typer
from rich.console import Console

from typetele.errors import TypeteleError

console = Console()
err_console = Console(stderr=True)


@contextmanager
def user_errors() -> Iterator[None]:
    """Turn a :class:`TypeteleError` into a red one-line message and exit code 2."""
    try:
        yield
    except TypeteleError as exc:
        err_console.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
        raise typer.Exit(code=2) from exc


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
