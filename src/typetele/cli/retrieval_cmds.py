"""``typetele retrieve``: a plan of manipulation types for a command (or a file of commands)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from typetele.cli.common import positive, print_error, print_json, print_warning, read_text_file, wrap_errors
from typetele.errors import TypeteleError


def _objects(text: str | None) -> list[str] | None:
    if not text:
        return None
    return [o.strip() for o in text.split(",") if o.strip()] or None


def _run_batch(retriever: Any, lines: list[str], backend: str, scene: list[str] | None, image: Path | None) -> None:
    """One JSON line per command line, in order; a failed line gets ``"error"`` and the rest go on."""
    failed = total = 0
    for line in lines:
        command = line.strip()
        if not command:
            continue
        total += 1
        try:
            plan = retriever.retrieve(command, objects=scene, image=image)
        except Exception as exc:
            failed += 1
            message = str(exc) if isinstance(exc, TypeteleError) else f"{type(exc).__name__}: {exc}"
            print_json({"command": command, "backend": backend, "steps": [], "error": message})
            continue
        for warning in plan.warnings:
            print_warning(f"{command!r}: {warning}")
        print_json(plan.as_dict())
    if failed:
        print_error(f"{failed} of {total} commands failed")
        raise typer.Exit(code=1)


@wrap_errors
def retrieve(
    command: str = typer.Argument(None, help='What to do, e.g. "pour water from the kettle into the cup".'),
    image: Path = typer.Option(None, "--image", help="Camera image to send with the command (openai backend)."),
    objects: str = typer.Option(None, "--objects", help='Objects in view, comma-separated: "pan, sauce bottle".'),
    backend: str = typer.Option("offline", "--backend", help="offline (default, no network) or openai."),
    json_output: bool = typer.Option(False, "--json", help="Print the plan as one JSON line."),
    batch: Path = typer.Option(
        None,
        "--batch",
        help='File with one command per line; prints one JSON plan per line (with an "error" where a line '
        "failed) and exits 1 at the end if any line failed.",
    ),
    base_url: str = typer.Option(None, "--base-url", help="OpenAI-compatible endpoint (openai backend)."),
    model: str = typer.Option(None, "--model", help="Model name at the endpoint (openai backend)."),
    timeout: float = typer.Option(
        None, "--timeout", callback=positive, help="Seconds per request (openai backend; default 10)."
    ),
) -> None:
    """Decompose COMMAND into steps and give each hand a manipulation type per step."""
    from typetele.retrieval.backends import make_retriever
    from typetele.retrieval.errors import RetrievalError

    if (command is None) == (batch is None):
        raise RetrievalError("give either a COMMAND or --batch FILE (one command per line)")
    lines = read_text_file(batch, "--batch file").splitlines() if batch is not None else []  # before the model loads
    options = {"base_url": base_url, "model": model, "timeout_s": timeout}
    retriever = make_retriever(backend, **{k: v for k, v in options.items() if v is not None})
    retriever.load()
    scene = _objects(objects)
    if batch is not None:
        _run_batch(retriever, lines, backend, scene, image)
        return
    plan = retriever.retrieve(command, objects=scene, image=image)
    for warning in plan.warnings:
        print_warning(warning)
    if json_output:
        print_json(plan.as_dict())
        return
    typer.echo(
        f"The task is divided into {len(plan.steps)} step{'s' if len(plan.steps) != 1 else ''} ({plan.backend}):"
    )
    for i, step in enumerate(plan.steps, start=1):
        typer.echo(f"Step {i}: {step.description}")
        typer.echo(f"  Left type: {step.left or 'None'}   Right type: {step.right or 'None'}")
