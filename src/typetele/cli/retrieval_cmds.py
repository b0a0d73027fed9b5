"""``typetele retrieve``: a plan of manipulation types for a command (or a file of commands)."""

from __future__ import annotations

from pathlib import Path

import typer

from typetele.cli.common import positive, print_json, print_warning, read_text_file, wrap_errors


def _objects(text: str | None) -> list[str] | None:
    if not text:
        return None
    return [o.strip() for o in text.split(",") if o.strip()] or None


@wrap_errors
def retrieve(
    command: str = typer.Argument(None, help='What to do, e.g. "pour water from the kettle into the cup".'),
    image: Path = typer.Option(None, "--image", help="Camera image to send with the command (openai backend)."),
    objects: str = typer.Option(None, "--objects", help='Objects in view, comma-separated: "pan, sauce bottle".'),
    backend: str = typer.Option("offline", "--backend", help="offline (default, no network) or openai."),
    json_output: bool = typer.Option(False, "--json", help="Print the plan as one JSON line."),
    batch: Path = typer.Option(None, "--batch", help="File with one command per line; prints one JSON plan per line."),
    base_url: str = typer.Option(None, "--base-url", help="OpenAI-compatible endpoint (openai backend)."),
    model: str = typer.Option(None, "--model", help="Model name at the endpoint (openai backend)."),
    timeout: float = typer.Option(None, "--timeout", callback=positive, help="Seconds per request (openai backend)."),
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
        for line in lines:
            if line.strip():
                plan = retriever.retrieve(line.strip(), objects=scene, image=image)
                for warning in plan.warnings:
                    print_warning(warning)
                print_json(plan.as_dict())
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
