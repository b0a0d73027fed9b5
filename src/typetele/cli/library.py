"""``typetele library ...``: list, show, validate, render, gallery and physics tests of the type library."""

from __future__ import annotations

from pathlib import Path

import typer

from typetele.cli.common import (
    console,
    err_console,
    file_path,
    folder_path,
    known_hand,
    make_app,
    number_in,
    one_of,
    print_error,
    print_json,
    wrap_errors,
)

app = make_app()


def _load(user_dir: list[Path] | None):
    from typetele.library import TypeLibrary

    return TypeLibrary.load(user_dir or None)


USER_DIR = typer.Option(None, "--user-dir", help="Extra type directory (repeatable); default: $TYPETELE_LIBRARY.")


@app.command("list")
@wrap_errors
def list_types(
    json_output: bool = typer.Option(False, "--json", help="Print the library as JSON."),
    user_dir: list[Path] = USER_DIR,
) -> None:
    """Every type: id, name, category and the hands it has postures for (taxonomy order)."""
    from typetele.library.taxonomy import CATEGORIES

    library = _load(user_dir)
    kinds = sorted(library, key=lambda t: CATEGORIES.index(t.category))
    if json_output:
        print_json(
            {
                "version": library.version,
                "types": [
                    {
                        "id": t.id,
                        "name": t.name,
                        "category": t.category,
                        "attributes": t.attributes.as_dict(),
                        "hands": list(t.hands),
                    }
                    for t in kinds
                ],
            }
        )
        return
    from rich.table import Table

    from typetele.library.taxonomy import CATEGORY_TITLES

    table = Table(title=f"TypeTele type library ({len(library)} types)")
    for column in ("id", "name", "category", "hands"):
        table.add_column(column)
    for t in kinds:
        table.add_row(t.id, t.name, CATEGORY_TITLES[t.category], ", ".join(t.hands))
    console.print(table)


@app.command("show")
@wrap_errors
def show(
    type_id: str = typer.Argument(..., help="Type id, e.g. tip_pinch."),
    hand: str | None = typer.Option(
        None, "--hand", callback=known_hand, help="Only this hand's postures, e.g. leap_right."
    ),
    json_output: bool = typer.Option(False, "--json", help="Print the type as JSON."),
    user_dir: list[Path] = USER_DIR,
) -> None:
    """One type in full: attributes, roles, finger roles and postures."""
    library = _load(user_dir)
    kind = library.get(type_id)
    data = kind.as_dict()
    if hand is not None:
        for role in kind.roles.values():
            kind.posture(hand, role.name)  # unknown hand -> clear error
        for role in data["roles"].values():
            role["postures"] = {hand: role["postures"][hand]}
    if json_output:
        print_json(data)
        return
    from rich.table import Table
    from rich.text import Text

    from typetele.library.taxonomy import TAXONOMY_PATH

    console.print(Text(f"{kind.name} ({kind.id}) - {' > '.join(TAXONOMY_PATH[kind.category])}", style="bold"))
    console.print(kind.description, markup=False)
    for key, value in kind.attributes.as_dict().items():
        console.print(Text.assemble(("  " + key, "cyan"), f": {value if isinstance(value, str) else ', '.join(value)}"))
    console.print(Text.assemble(("  hand roles", "cyan"), f": {dict(kind.hand_roles)}"))
    for role_name, role in data["roles"].items():
        console.print(
            Text.assemble(
                (f"role {role_name}", "bold"),
                f": finger roles {role['finger_roles'] or 'each finger follows its own'}",
            )
        )
        for hand_name, pair in role["postures"].items():
            table = Table(title=f"{hand_name}", show_edge=False)
            table.add_column("joint")
            table.add_column("stretch (rad)", justify="right")
            table.add_column("contract (rad)", justify="right")
            for joint in pair["stretch"]:
                table.add_row(joint, f"{pair['stretch'][joint]:+.3f}", f"{pair['contract'][joint]:+.3f}")
            console.print(table)


@app.command("validate")
@wrap_errors
def validate(
    path: Path | None = typer.Argument(None, help="A type file or a directory of them (default: the whole library)."),
) -> None:
    """Check type files: schema, joint names, joint limits on each hand model and unique ids.

    Every bad file gets one line (file, field, what is valid); exit code 2 if any was bad.
    """
    from typetele.library.library import BUILTIN_DIR, user_library_dirs, validate_type_files

    paths = [path] if path is not None else [BUILTIN_DIR, *user_library_dirs()]
    report = validate_type_files(paths)
    for problem in report.problems:
        print_error(str(problem))
    checked = len(report.valid) + len(report.problems)
    if report.problems:
        typer.echo(f"{len(report.valid)} of {checked} type files valid; {len(report.problems)} bad")
        raise typer.Exit(code=2)
    if not report.valid:
        print_error(f"no type files (*.json) in {', '.join(str(p) for p in paths)}")
        raise typer.Exit(code=2)
    console.print(f"[green]ok[/]: {len(report.valid)} types valid on {', '.join(report.hands)}", highlight=False)


@app.command("render")
@wrap_errors
def render(
    type_id: str = typer.Argument(..., help="Type id."),
    hand: str = typer.Option("leap_right", "--hand", callback=known_hand, help="Hand model."),
    out: Path = typer.Option(..., "--out", callback=file_path, help="PNG file to write."),
    role: str | None = typer.Option(None, "--role", help="Role of a bimanual type (default: the hand's own)."),
    user_dir: list[Path] = USER_DIR,
) -> None:
    """Stretch and contract of one type side by side, as a PNG."""
    from typetele.library.render import type_sheet

    library = _load(user_dir)
    sheet = type_sheet(library.get(type_id), hand, library.vectors, role)
    out.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(out)
    typer.echo(f"wrote {out}")


@app.command("gallery")
@wrap_errors
def gallery(
    hand: str = typer.Option("leap_right", "--hand", callback=known_hand, help="Hand model."),
    out: Path = typer.Option(..., "--out", callback=file_path, help="PNG file to write."),
    columns: int = typer.Option(5, min=1, max=100, help="Types per row."),
    type_ids: list[str] = typer.Option(None, "--type", help="Only these types (repeatable; default: all)."),
    tile: int = typer.Option(220, min=64, max=1024, help="Pixels per picture (each type has four)."),
    user_dir: list[Path] = USER_DIR,
) -> None:
    """One labelled sheet of every type for one hand: stretch | contract, from the palm side and the
    side, with the objects they hold (bimanual types as pairs)."""
    from rich.progress import track

    from typetele.library.render import contact_sheet

    library = _load(user_dir)
    from typetele.library.taxonomy import CATEGORIES

    chosen = [library.get(t) for t in type_ids] if type_ids else list(library)
    kinds = sorted((t for t in chosen if hand in t.hands), key=lambda t: CATEGORIES.index(t.category))
    if not kinds:
        from typetele.errors import TypeteleError

        with_postures = sorted({h for t in library for h in t.hands})
        raise TypeteleError(f"no type has postures for hand {hand!r}; valid: {', '.join(with_postures)}")
    sheet = contact_sheet(
        kinds, hand, library.vectors, columns=columns, tile=tile, progress=lambda it: track(it, "rendering")
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(out)
    typer.echo(f"wrote {out} ({len(kinds)} types)")


@app.command("test")
@wrap_errors
def test_types(
    type_ids: list[str] = typer.Argument(None, help="Type ids (default: every type)."),
    hand: list[str] = typer.Option(
        ["leap_right"], "--hand", callback=lambda v: [known_hand(h) for h in v], help="Hand model (repeatable)."
    ),
    json_output: bool = typer.Option(False, "--json", help="Print one JSON report instead of a table."),
    markdown: Path | None = typer.Option(
        None, "--markdown", callback=file_path, help="Also write the table as markdown to this file."
    ),
    figures: Path | None = typer.Option(
        None,
        "--figures",
        callback=folder_path,
        help="Draw each type (once per hand family; left hands are mirror images) into this folder as "
        "WebP, linked from the --markdown table.",
    ),
    figure_size: int = typer.Option(96, "--figure-size", min=32, max=512, help="Pixels per figure panel."),
    jobs: int = typer.Option(1, "--jobs", min=1, max=64, help="Worker processes."),
    user_dir: list[Path] = USER_DIR,
) -> None:
    """Physics tests of types: hold tests (object displacement per gravity direction), the function test
    of a non-grasp type, the pair test of a bimanual one, and self-collision. Exit code 1 if any fails."""
    import time

    from typetele.library.type_tests import TABLE_HEADER, run_many, table_rows

    started = time.monotonic()

    library = _load(user_dir)
    kinds = [library.get(t) for t in type_ids] if type_ids else list(library)
    work = []
    for kind in kinds:
        for i, hand_name in enumerate(hand):
            if hand_name not in kind.hands:
                continue
            family_done = any(h.rsplit("_", 1)[0] == hand_name.rsplit("_", 1)[0] for h in hand[:i])
            work.append((kind.id, hand_name, not family_done))
    reports = run_many(work, library, jobs)
    if not reports:
        from typetele.errors import TypeteleError

        raise TypeteleError(f"no type of {', '.join(t.id for t in kinds)} has postures for {', '.join(hand)}")
    failed = sum(not r.ok for r in reports)
    drawn = _draw_figures(reports, library, figures, figure_size, markdown, jobs) if figures is not None else None
    if markdown is not None:
        markdown.parent.mkdir(parents=True, exist_ok=True)
        markdown.write_text(_type_tests_markdown(reports, drawn), encoding="utf-8")
    if json_output:
        print_json(
            {"hands": hand, "types": [r.as_dict() for r in reports], "passed": len(reports) - failed, "failed": failed}
        )
    else:
        from rich.table import Table

        table = Table(title=f"type tests on {', '.join(hand)}: {len(reports) - failed} of {len(reports)} pass")
        for column in TABLE_HEADER:
            table.add_column(column, justify="right" if column.endswith("mm") else "left")
        for row in table_rows(reports):
            table.add_row(*row)
        console.print(table)
        for report in reports:
            problems = report.self_collision + report.checks
            problems += [f"hold {h.name}: {p}" for h in report.holds for p in h.problems]
            problems += [f"function: {p}" for p in (report.function.problems if report.function else [])]
            problems += [f"pair: {p}" for p in (report.pair.problems if report.pair else [])]
            for problem in problems:
                print_error(f"{report.type_id} on {report.hand}: {problem}", label="fail")
        typer.echo(f"{len(reports)} type and hand pairs tested in {time.monotonic() - started:.0f} s")
    if failed:
        raise typer.Exit(1)


def _draw_figures(
    reports, library, folder: Path, size: int, markdown: Path | None, jobs: int
) -> dict[tuple[str, str], str]:
    """(type, hand) -> figure path (relative to the markdown file's folder when one is written)."""
    import os

    from typetele.library.type_tests import draw_many

    folder.mkdir(parents=True, exist_ok=True)
    first: dict[tuple[str, str], str] = {}  # (type, family) -> the first hand of the family tested
    for report in reports:
        first.setdefault((report.type_id, report.hand.rsplit("_", 1)[0]), report.hand)
    work = [(t, h, str(folder / f"{t}_{family}.webp"), size) for (t, family), h in first.items()]
    paths = dict(zip(first, draw_many(work, library, jobs), strict=True))
    shown = {
        key: (os.path.relpath(path, markdown.parent) if markdown is not None else path).replace(os.sep, "/")
        for key, path in paths.items()
    }
    return {(r.type_id, r.hand): shown[r.type_id, r.hand.rsplit("_", 1)[0]] for r in reports}


def _type_tests_markdown(reports, figures: dict[tuple[str, str], str] | None) -> str:
    from typetele.library.hold_test import MAX_DISPLACEMENT
    from typetele.library.type_tests import SUMMARY_HEADER, markdown_table, summary_rows

    hands = ", ".join(dict.fromkeys(r.hand for r in reports))
    lines = [
        "# Type tests",
        "",
        f"Written by `typetele library test --markdown` on {hands}. A hold test passes when each test object",
        f"moves less than {MAX_DISPLACEMENT * 1000:.0f} mm in 1 s with gravity along each palm-frame direction",
        "(columns in mm); non-grasp types have a function test, bimanual types a pair test. Figures: stretch |",
        "contract from the palm side (top) and the side (bottom), one per hand family (left hands are mirror",
        "images).",
        "",
        "| " + " | ".join(SUMMARY_HEADER) + " |",
        "|" + "---|" * len(SUMMARY_HEADER),
        *("| " + " | ".join(row) + " |" for row in summary_rows(reports)),
        "",
        markdown_table(reports, figures),
        "",
    ]
    return "\n".join(lines)


@app.command("design")
@wrap_errors
def design(
    type_ids: list[str] = typer.Argument(None, help="Built-in type ids (default: all with a LEAP recipe)."),
) -> None:
    """Re-design built-in postures on the LEAP model and rewrite their type files (for maintainers)."""
    from typetele.library.authoring import redesign
    from typetele.library.recipes_leap import RECIPES

    for type_id in type_ids or list(RECIPES):
        redesign(type_id, log=console.print)


def _floats(text: str, what: str) -> tuple[float, float, float]:
    import math

    from typetele.errors import TypeteleError

    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise TypeteleError(f"{what} must be three comma-separated finite numbers, got {text!r}")
    return values  # type: ignore[return-value]


def _vector_option(ctx: typer.Context, param: typer.CallbackParam, value: str) -> str:
    """Option callback: three comma-separated finite numbers."""
    from typetele.errors import TypeteleError

    try:
        _floats(value, param.opts[0] if param.opts else "value")
    except TypeteleError as exc:
        raise typer.BadParameter(str(exc)) from None
    return value


@app.command("adjust")
@wrap_errors
def adjust(
    type_id: str = typer.Argument(..., help="The type to start from."),
    finger: list[str] = typer.Option(..., "--finger", help="Fingertip to move (repeat for several)."),
    offset: str = typer.Option(
        "0,0,0", "--offset", callback=_vector_option, help="Translation x,y,z in m (applied to every --finger)."
    ),
    rotation: str = typer.Option("0,0,0", "--rotation", callback=_vector_option, help="Rotation vector x,y,z in rad."),
    frame: str = typer.Option(
        "tip", "--frame", callback=one_of("tip", "palm"), help="Offset frame: tip (the fingertip's own) or palm."
    ),
    which: str = typer.Option(
        "contract",
        "--which",
        callback=one_of("stretch", "contract", "both"),
        help="Posture to adjust: stretch, contract or both.",
    ),
    new_id: str = typer.Option(..., "--new-id", help="Id of the adjusted type."),
    out: Path = typer.Option(
        ..., "--out", callback=folder_path, help="User library directory to write the new type file into."
    ),
    tolerance: float = typer.Option(
        1.0,
        "--tolerance",
        callback=number_in(0.0, 100.0, low_open=True),
        help="Refuse if a fingertip would land further than this from its target, mm.",
    ),
    user_dir: list[Path] = USER_DIR,
) -> None:
    """Make a new type by moving fingertips of an existing one: q' = IK(FK(q) · T_delta), warm-started.

    Prints how far each moved fingertip lands from its target (the IK residual).
    """
    import json

    from typetele.library.adjust import FingertipOffset, adjust_type_report
    from typetele.library.schema import parse_type

    library = _load(user_dir)
    offsets = [
        FingertipOffset(
            finger=f, translation=_floats(offset, "--offset"), rotation=_floats(rotation, "--rotation"), frame=frame
        )
        for f in finger
    ]
    adjusted = adjust_type_report(library, type_id, offsets, new_id=new_id, which=which, tolerance=tolerance / 1000)
    for (role_name, hand, posture), residuals in adjusted.residuals.items():
        shown = "  ".join(f"{f} {r * 1000:.2f} mm" for f, r in residuals.items())
        typer.echo(f"residual {hand} {role_name} {posture}: {shown} (tolerance {tolerance:.2f} mm)")
    kind = adjusted.kind
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{new_id}.json"
    data = kind.as_dict()
    parse_type(data, str(path))  # the same validation as any user file
    path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    typer.echo(f"wrote {path}; use it with --user-dir {out} or TYPETELE_LIBRARY={out}")


def _transfer_hands(value: str) -> list[str]:
    """Hands named by ``--to``: a hand (``allegro_right``), a family (``allegro``) or ``all``."""
    from typetele.errors import UnknownNameError
    from typetele.library.transfer import TRANSFER_HANDS

    if value == "all":
        return list(TRANSFER_HANDS)
    if value in TRANSFER_HANDS:
        return [value]
    family = [h for h in TRANSFER_HANDS if h.rsplit("_", 1)[0] == value]
    if not family:
        families = sorted({h.rsplit("_", 1)[0] for h in TRANSFER_HANDS})
        raise UnknownNameError("hand to transfer to (a hand, a family or all)", value, [*TRANSFER_HANDS, *families])
    return family


def _transfer_outcome(result) -> str:  # type: ignore[no-untyped-def]
    """One line of progress for a transferred role."""
    if result.self_collisions:
        return "self-collides, not written"
    if result.fit is None:
        return "written"
    fit = result.fit
    return f"written, {len(fit.problems_before)} -> {len(fit.problems)} test problems ({fit.candidate})"


@app.command("refine")
@wrap_errors
def refine(
    type_ids: list[str] = typer.Argument(..., help="Type ids to refine."),
    hand: list[str] = typer.Option(
        ..., "--hand", callback=lambda v: [known_hand(h) for h in v], help="Hand model (repeatable)."
    ),
    role: str | None = typer.Option(None, "--role", help="Only this role (default: every role with postures)."),
    iterations: int = typer.Option(
        80, "--iterations", callback=number_in(0, 2000), help="Random steps to judge (0: the sweeps alone)."
    ),
    seed: int = typer.Option(0, "--seed", callback=number_in(0, 2**31 - 1), help="Search seed."),
    sweeps: int = typer.Option(
        3, "--sweeps", callback=number_in(0, 10),
        help="Coordinate sweeps (one joint at a time) after the random search, where tests still fail.",
    ),
    keep_better: bool = typer.Option(
        False, "--keep-better", help="Also write a posture that fails as many tests by less (the next pass's start).",
    ),
    finger: list[str] = typer.Option(None, "--finger", help="Finger to search (repeatable; default: those that hold)."),
    proof: str | None = typer.Option(
        None, "--proof", help="A task whose scripted solution must still succeed (e.g. spray for trigger_grasp)."
    ),
    proof_seeds: str = typer.Option("0", "--proof-seeds", help="Comma-separated seeds of the --proof task."),
    proof_operator: str | None = typer.Option(
        None, "--proof-operator", callback=lambda v: v if v is None else one_of("scripted", "practised")(v),
        help="Prove through teleoperation trials of this operator (scripted or practised, LEAP hands): as many "
        "must succeed as with the stored posture. Default: the task's scripted solution must succeed.",
    ),
    directory: Path | None = typer.Option(
        None, "--dir", callback=folder_path, help="Folder of type files to rewrite (default: the built-in library)."
    ),
    json_output: bool = typer.Option(False, "--json", help="Print one JSON report instead of lines."),
) -> None:
    """Refine stored postures in joint space until the type's own tests pass (for maintainers).

    A seeded local search over the joints of the fingers that hold (a finger on a trigger or a pump
    head only when that part is not pushed far enough): a step is kept when fewer of the tests
    `library test` runs fail, or as many and the postures miss by less (static checks' shortfall, hold
    displacements, how far the closing moves the object, a function test's shortfall); then, where
    tests still fail, coordinate sweeps turn one joint at a time. The contract is searched, or the
    stretch of a press or sweep, or a stretch that overlaps an object. A bimanual type given both hands
    of a family whose pair test fails then has both hands searched together (a row with role "pair").
    The improved postures are written into the type file; a role already passing is left as it is.
    Exit code 1 if a role still fails.
    """
    from typetele.errors import TypeteleError
    from typetele.library.authoring import refine_postures
    from typetele.library.library import BUILTIN_DIR

    try:
        seeds = tuple(int(s) for s in proof_seeds.split(","))
    except ValueError:
        raise TypeteleError(f"--proof-seeds must be comma-separated integers, got {proof_seeds!r}") from None
    if proof is not None:
        from typetele.sim.tasks import make_task

        make_task(proof)  # unknown task -> clear error before any search
    rows = []
    for type_id in type_ids:
        rows += refine_postures(
            type_id, list(hand), role=role, directory=directory or BUILTIN_DIR, iterations=iterations, seed=seed,
            fingers=finger or None, proof=proof, proof_seeds=seeds, proof_operator=proof_operator, sweeps=sweeps,
            keep_better=keep_better,
            log=lambda line: err_console.print(line, highlight=False, soft_wrap=True),
        )
    failing = [r for r in rows if r["problems"]]
    if json_output:
        print_json({"roles": rows, "failing": len(failing)})
    else:
        for r in rows:
            console.print(f"{r['type']}/{r['role']} on {r['hand']}: {len(r['problems_before'])} -> "
                          f"{len(r['problems'])} problems{' (written)' if r['written'] else ''}"
                          + (f": {r['problems'][0]}" if r["problems"] else ""), highlight=False, soft_wrap=True)
    if failing:
        raise typer.Exit(code=1)


@app.command("transfer")
@wrap_errors
def transfer(
    to: list[str] = typer.Option(..., "--to", help="Hand (allegro_right), family (allegro) or all; repeatable."),
    type_ids: list[str] = typer.Argument(None, help="Type ids (default: every type with LEAP postures)."),
    directory: Path | None = typer.Option(
        None, "--dir", callback=folder_path, help="Folder of type files to rewrite (default: the built-in library)."
    ),
    json_output: bool = typer.Option(False, "--json", help="Print one JSON report instead of a table."),
    fit: bool = typer.Option(
        True, "--fit/--no-fit", help="Fit each contract in physics until the type's tests pass (see below)."
    ),
    refine_iterations: int = typer.Option(
        80, "--refine-iterations", callback=number_in(0, 2000),
        help="Postures the fit's last stage judges in joint space (0: no joint-space search).",
    ),
) -> None:
    """Derive each type's postures for another hand from its LEAP design and write them into the type files.

    LEAP fingertip targets are mapped through both hands' knuckle frames and finger lengths, solved
    on the target hand (mimic joints follow their leaders), then checked for self-collision along the
    stretch-to-contract path. With --fit (the default) each role is then judged by the type's own tests
    (static checks, hold tests, function test); when it fails, the fingers meant for its objects close
    onto them from the stretch posture, stop at first touch and press on step by step, a finger that sinks
    more than 10 mm into its object is also tried eased back towards stretch, and the candidate
    with the fewest problems is kept; one still failing is last searched in joint space (the search of
    `library refine`). Roles that still self-collide are reported and not written (exit code 2).
    """
    import json

    from typetele.library.library import BUILTIN_DIR, load_type_directory
    from typetele.library.schema import parse_type
    from typetele.library.transfer import HandTransfer, transfer_type, write_postures

    folder = directory or BUILTIN_DIR
    hands = [h for value in to for h in _transfer_hands(value)]
    kinds = {k.id: k for k in load_type_directory(folder)}
    from typetele.library import TypeLibrary

    library = TypeLibrary(kinds.values())
    chosen = type_ids or [k for k in kinds if any(r.postures.get("leap_right") for r in kinds[k].roles.values())]
    for type_id in chosen:
        library.get(type_id)  # unknown id -> clear error
    rows: list[dict] = []
    failed = 0
    for hand_name in hands:
        transfer_to = HandTransfer(hand_name)
        for type_id in chosen:
            kind = library.get(type_id)
            results = transfer_type(kind, transfer_to, library.vectors, fit=fit, refine_iterations=refine_iterations)
            clean = [r for r in results if not r.self_collisions]
            failed += len(results) - len(clean)
            path = Path(kind.source)
            data = json.loads(path.read_text(encoding="utf-8"))
            data = write_postures(data, clean, transfer_to.target)
            parse_type(data, str(path))  # the same validation as any type file
            path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
            for r in results:
                rows.append(
                    {
                        "type": r.type_id,
                        "role": r.role,
                        "hand": r.hand,
                        "written": not r.self_collisions,
                        "stretch_residual_mm": round(max(r.stretch.residuals.values()) * 1000, 2),
                        "contract_residual_mm": round(max(r.contract.residuals.values()) * 1000, 2),
                        "contract_design_offset_mm": round(max(r.contract.design_offsets.values()) * 1000, 2),
                        "self_collisions": r.self_collisions,
                        "not_touching": {str(k): v for k, v in r.not_touching.items() if v},
                        "fit": None if r.fit is None else {
                            "candidate": r.fit.candidate,
                            "tried": r.fit.tried,
                            "problems_before": r.fit.problems_before,
                            "problems": r.fit.problems,
                        },
                    }
                )
                err_console.print(
                    f"{r.hand} {r.type_id}/{r.role}: {_transfer_outcome(r)}", highlight=False, soft_wrap=True
                )
    if json_output:
        print_json({"hands": hands, "roles": rows, "self_colliding": failed})
    else:
        from rich.table import Table

        table = Table(title=f"transfer to {', '.join(hands)}")
        for column in ("hand", "type/role", "residual stretch/contract mm", "self-collision", "not touching"):
            table.add_column(column)
        for row in rows:
            table.add_row(
                row["hand"],
                f"{row['type']}/{row['role']}",
                f"{row['stretch_residual_mm']:.1f} / {row['contract_residual_mm']:.1f}",
                "; ".join(row["self_collisions"][:1]) or "none",
                ", ".join(f"{k}: {v}" for k, v in row["not_touching"].items()) or "-",
            )
        console.print(table)
    if failed:
        print_error(f"{failed} role(s) still self-collide and were not written")
        raise typer.Exit(code=2)
