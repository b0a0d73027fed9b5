"""Every physics test of a type on one hand: its hold tests, function test, pair test and checks.

:func:`run_type_tests` runs, for one type and one hand model, what applies to it: the static checks
of :mod:`typetele.library.checks` (self-collision along stretch -> contract, intended fingers
touching their objects), each hold test of the hand's role (:mod:`typetele.library.hold_test`),
the function test of a non-grasp type (:mod:`typetele.library.function_test`) and, for a
bimanual type, the pair test with the other hand of the same family. ``typetele library test``
prints the result per type and as a table.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from typetele.library.function_test import FunctionResult, function_test
from typetele.library.hold_test import DIRECTIONS, HoldResult, hold_test, pair_test
from typetele.library.schema import ManipulationType


@dataclass
class TypeTestReport:
    """All tests of one type on one hand.

    Attributes:
        type_id, hand: what was tested.
        self_collision: problems of the self-collision check (empty: none).
        checks: other problems of the static checks.
        holds: the role's hold tests.
        function: the function test, for a non-grasp type.
        pair: the pair test, for a bimanual type.
    """

    type_id: str
    hand: str
    self_collision: list[str] = field(default_factory=list)
    checks: list[str] = field(default_factory=list)
    holds: list[HoldResult] = field(default_factory=list)
    function: FunctionResult | None = None
    pair: HoldResult | None = None

    @property
    def ok(self) -> bool:
        return (
            not self.self_collision
            and not self.checks
            and all(h.ok for h in self.holds)
            and (self.function is None or self.function.ok)
            and (self.pair is None or self.pair.ok)
        )

    def as_dict(self) -> dict[str, object]:
        return {
            "type": self.type_id,
            "hand": self.hand,
            "ok": self.ok,
            "self_collision": {"ok": not self.self_collision, "problems": self.self_collision},
            "checks": {"ok": not self.checks, "problems": self.checks},
            "holds": [h.as_dict() for h in self.holds],
            "function": self.function.as_dict() if self.function is not None else None,
            "pair": self.pair.as_dict() if self.pair is not None else None,
        }


def run_type_tests(kind: ManipulationType, hand_name: str, vectors, *, pair: bool = True) -> TypeTestReport:
    """Run every test of ``kind`` that applies on ``hand_name``; ``vectors`` is ``TypeLibrary.vectors``.

    A bimanual type is tested in the role its side takes (and, with ``pair``, as a pair with the
    same family's other hand).
    """
    from typetele.library.checks import check_role
    from typetele.robots.hands import load_hand

    hand = load_hand(hand_name)
    role = kind.hand_roles.get(hand.spec.side, next(iter(kind.roles)))
    v = vectors(kind.id, hand_name, role)
    report = TypeTestReport(kind.id, hand_name)
    static = check_role(kind, role, hand_name, v.stretch, v.contract)
    for problem in static.problems:
        (report.self_collision if problem.startswith("self-collision") else report.checks).append(problem)
    for hold in kind.roles[role].holds:
        report.holds.append(hold_test(hand_name, v.stretch, v.contract, hold))
    if kind.function is not None:
        report.function = function_test(kind, hand_name, v.stretch, v.contract)
    if pair and kind.pair is not None:
        report.pair = pair_test(kind, hand.spec.family, vectors)
    return report


#: what worker processes of :func:`run_many` read (set before the pool forks)
_SHARED: dict[str, object] = {}


def _run_one(job: tuple[str, str, bool]) -> TypeTestReport:
    library = _SHARED["library"]
    return run_type_tests(library.get(job[0]), job[1], library.vectors, pair=job[2])  # type: ignore[attr-defined]


def _draw_one(job: tuple[str, str, str, int]) -> str:
    library = _SHARED["library"]
    type_id, hand_name, path, size = job
    figure = type_figure(library.get(type_id), hand_name, library.vectors, size=size)  # type: ignore[attr-defined]
    figure.save(path, quality=60, method=6)
    return path


def _mapped(function, jobs: list, library, processes: int) -> list:
    if processes <= 1 or len(jobs) <= 1:
        _SHARED["library"] = library
        try:
            return [function(job) for job in jobs]
        finally:
            _SHARED.clear()
    import multiprocessing

    _SHARED["library"] = library
    try:
        with multiprocessing.get_context("fork").Pool(min(processes, len(jobs))) as pool:
            return pool.map(function, jobs, chunksize=1)
    finally:
        _SHARED.clear()


def run_many(jobs: Sequence[tuple[str, str, bool]], library, processes: int = 1) -> list[TypeTestReport]:
    """:func:`run_type_tests` of each (type id, hand, pair) of ``library`` (a ``TypeLibrary``), in
    order, on ``processes`` worker processes."""
    return _mapped(_run_one, list(jobs), library, processes)


def draw_many(jobs: Sequence[tuple[str, str, str, int]], library, processes: int = 1) -> list[str]:
    """:func:`type_figure` of each (type id, hand, WebP path, panel px), saved; the paths, in order."""
    return _mapped(_draw_one, list(jobs), library, processes)


# --------------------------------------------------------------------------- tables


def _hold_cell(result: HoldResult | None) -> list[str]:
    if result is None:
        return ["" for _ in DIRECTIONS]
    return [f"{result.displacement[d] * 1000:.0f}" if d in result.displacement else "" for d in DIRECTIONS]


def table_rows(reports: Sequence[TypeTestReport]) -> list[list[str]]:
    """One row per hold test (or per type without one): type, hand, test, mm per direction, function,
    self-collision, the first other check's problem, verdict."""
    rows = []
    for report in reports:
        function = ""
        if report.function is not None:
            function = f"{report.function.test}: {'pass' if report.function.ok else 'FAIL'}"
        collision = "none" if not report.self_collision else "YES"
        checks = (
            "ok"
            if not report.checks
            else report.checks[0] + (f" (+{len(report.checks) - 1})" if len(report.checks) > 1 else "")
        )
        tests: list[tuple[str, HoldResult | None]] = [(h.name, h) for h in report.holds]
        if report.pair is not None:
            tests.append(("pair", report.pair))
        if not tests:
            tests = [("-", None)]
        for name, result in tests:
            ok = report.ok if result is None else (result.ok and not report.self_collision and not report.checks)
            rows.append(
                [
                    report.type_id,
                    report.hand,
                    name,
                    *_hold_cell(result),
                    function,
                    collision,
                    checks,
                    "pass" if ok else "FAIL",
                ]
            )
    return rows


TABLE_HEADER = [
    "type",
    "hand",
    "hold test",
    *(f"{d} mm" for d in DIRECTIONS),
    "function",
    "self-collision",
    "other checks",
    "result",
]


def markdown_table(reports: Sequence[TypeTestReport], figures: dict[tuple[str, str], str] | None = None) -> str:
    """The reports as a markdown table (hold displacement per gravity direction in mm).

    ``figures`` maps (type id, hand) to an image path written into a last column, on the first
    row of each type and hand.
    """
    header = [*TABLE_HEADER, "figure"] if figures is not None else TABLE_HEADER
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    last = None
    for row in table_rows(reports):
        if figures is not None:
            key = (row[0], row[1])
            path = figures.get(key) if key != last else None
            row = [*row, f"![{row[0]} on {row[1]}]({path})" if path else ""]
            last = key
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)


def summary_rows(reports: Sequence[TypeTestReport]) -> list[list[str]]:
    """Per hand: types tested, and how many pass their hold tests, function test, self-collision, all."""
    rows = []
    for hand in dict.fromkeys(r.hand for r in reports):
        mine = [r for r in reports if r.hand == hand]
        holding = [r for r in mine if r.holds or r.pair is not None]
        functional = [r for r in mine if r.function is not None]
        rows.append(
            [
                hand,
                str(len(mine)),
                f"{sum(all(h.ok for h in r.holds) and (r.pair is None or r.pair.ok) for r in holding)}/{len(holding)}",
                f"{sum(r.function.ok for r in functional)}/{len(functional)}",
                f"{sum(not r.self_collision for r in mine)}/{len(mine)}",
                f"{sum(r.ok for r in mine)}/{len(mine)}",
            ]
        )
    return rows


SUMMARY_HEADER = [
    "hand",
    "types",
    "hold and pair tests pass",
    "function test passes",
    "free of self-collision",
    "all pass",
]


def type_figure(kind: ManipulationType, hand_name: str, vectors, *, size: int = 96):
    """PIL image of ``kind`` on ``hand_name``, unlabelled: columns stretch | contract, rows palm side | side
    (``size`` px per panel; a bimanual type as its pair)."""
    import numpy as np
    from PIL import Image

    from typetele.library.render import type_images

    views = type_images(kind, hand_name, vectors, size=size)
    return Image.fromarray(np.concatenate([np.concatenate(views[v], axis=1) for v in views], axis=0))
