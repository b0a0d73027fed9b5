"""The retrieval evaluation set and the judge of a plan against it.

Each line of the set (JSON Lines) is one environment::

    {"id": "s01_tennis_ball", "kind": "single" | "multi", "command": "...",
     "style": "written" | "spoken",             # optional (default written): how it was said
     "scene": ["objects", "in view"],            # optional, passed as --objects
     "objects": [{"name": "tennis ball", "suitable": ["power_sphere_grasp", ...],
                  "hand": "left" | "right",         # optional: the type must be on that hand
                  "required": false}]}              # optional: may be served, need not be

A plan succeeds when every required object is served by one of its suitable types (on
its hand, if given) and the plan sprays no extra types: every type it uses suits some
object of the environment, and it uses at most two distinct types per object (a grasp and a
re-grasp such as a hand-over).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from typetele.library import TypeLibrary
from typetele.retrieval.errors import RetrievalError
from typetele.retrieval.plan import Plan

KINDS = ("single", "multi")
STYLES = ("written", "spoken")
BUILTIN_SET = "eval_set.jsonl"
DEV_SET = "dev_set.jsonl"  # the set retrieval is tuned on
HELDOUT_SET = "heldout_set.jsonl"  # frozen before tuning; never tuned on
HELDOUT_SHA256 = "8e3bf9a4a23fedbec0547d23479665ec06794ac5b83ef60880a8319f0d79c171"  # as committed, frozen
PACKAGED_SETS = {"builtin": BUILTIN_SET, "dev": DEV_SET, "heldout": HELDOUT_SET}


@dataclass(frozen=True)
class EvalObject:
    name: str
    suitable: frozenset[str]
    hand: str | None = None
    required: bool = True


@dataclass(frozen=True)
class Environment:
    id: str
    kind: str
    command: str
    objects: tuple[EvalObject, ...]
    scene: tuple[str, ...] = ()
    style: str = "written"


@dataclass(frozen=True)
class Verdict:
    success: bool
    reasons: tuple[str, ...] = field(default=())


def _fail(source: str, line: int, problem: str) -> RetrievalError:
    return RetrievalError(f"{source}:{line}: {problem}")


def parse_environment(data: Any, library: TypeLibrary, source: str = "<memory>", line: int = 0) -> Environment:
    """One environment from its JSON form, every type id checked against ``library``."""
    if not isinstance(data, dict):
        raise _fail(source, line, "expected a JSON object")
    for key in ("id", "kind", "command", "objects"):
        if key not in data:
            raise _fail(source, line, f"missing field {key!r}")
    if data["kind"] not in KINDS:
        raise _fail(source, line, f"field 'kind': {data['kind']!r} is not one of {', '.join(KINDS)}")
    if not isinstance(data["objects"], list) or not data["objects"]:
        raise _fail(source, line, "field 'objects': expected a non-empty list")
    objects = []
    for k, raw in enumerate(data["objects"]):
        suitable = raw.get("suitable") if isinstance(raw, dict) else None
        if not isinstance(suitable, list) or not suitable:
            raise _fail(source, line, f"objects[{k}]: expected 'suitable': a non-empty list of type ids")
        unknown = [s for s in suitable if s not in library]
        if unknown:
            raise _fail(source, line, f"objects[{k}] ({raw.get('name')}): unknown type ids {unknown}")
        hand = raw.get("hand")
        if hand not in (None, "left", "right"):
            raise _fail(source, line, f"objects[{k}]: 'hand' must be left or right, got {hand!r}")
        objects.append(
            EvalObject(str(raw.get("name", f"object {k}")), frozenset(suitable), hand, bool(raw.get("required", True)))
        )
    scene = data.get("scene") or ()
    style = data.get("style", "written")
    if style not in STYLES:
        raise _fail(source, line, f"field 'style': {style!r} is not one of {', '.join(STYLES)}")
    return Environment(str(data["id"]), data["kind"], str(data["command"]), tuple(objects), tuple(scene), style)


def load_environments(path: str | Path | None = None, library: TypeLibrary | None = None) -> list[Environment]:
    """The built-in evaluation set, a packaged set by name (``builtin``, ``dev``, ``heldout``), or the
    JSON Lines file at ``path``."""
    library = library if library is not None else TypeLibrary.load()
    if path is None or str(path) in PACKAGED_SETS:
        name = PACKAGED_SETS[str(path)] if path is not None else BUILTIN_SET
        text = resources.files("typetele.retrieval").joinpath("data").joinpath(name).read_text(encoding="utf-8")
        source = name
    else:
        try:
            text = Path(path).read_text(encoding="utf-8")
        except OSError as exc:
            raise RetrievalError(f"cannot read the evaluation set {path}: {exc}") from exc
        source = str(path)
    envs = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        try:
            data = json.loads(line)
        except json.JSONDecodeError as exc:
            raise _fail(source, number, f"not valid JSON: {exc}") from exc
        envs.append(parse_environment(data, library, source, number))
    if not envs:
        raise RetrievalError(f"the evaluation set {source} has no environments")
    return envs


def judge(plan: Plan, env: Environment) -> Verdict:
    """Whether ``plan`` serves every object of ``env`` with a suitable type and sprays no extras."""
    uses = plan.uses()
    reasons: list[str] = []
    for obj in env.objects:
        if not obj.required:
            continue
        served = any(t in obj.suitable and (obj.hand is None or side == obj.hand) for _, side, t in uses)
        if not served:
            where = f" on the {obj.hand} hand" if obj.hand else ""
            reasons.append(f"{obj.name}: no suitable type{where} (wanted one of {sorted(obj.suitable)})")
    allowed = set().union(*(o.suitable for o in env.objects))
    extra = [t for t in plan.type_ids if t not in allowed]
    if extra:
        reasons.append(f"types that suit no object: {extra}")
    if len(plan.type_ids) > 2 * len(env.objects):  # a grasp and a re-grasp (hand-over) per object at most
        reasons.append(f"{len(plan.type_ids)} distinct types for {len(env.objects)} objects")
    return Verdict(not reasons, tuple(reasons))


@dataclass
class KindResult:
    total: int = 0
    passed: int = 0

    @property
    def rate(self) -> float:
        return self.passed / self.total if self.total else 0.0


def summarise(verdicts: Iterable[tuple[Environment, Verdict]]) -> dict[str, KindResult]:
    """Results per kind (``single``, ``multi``) and per kind and style (``single_spoken``...)."""
    out = {kind: KindResult() for kind in KINDS}
    out.update({f"{kind}_{style}": KindResult() for kind in KINDS for style in STYLES})
    for env, verdict in verdicts:
        for key in (env.kind, f"{env.kind}_{env.style}"):
            out[key].total += 1
            out[key].passed += int(verdict.success)
    return out


def kinds_present(envs: Sequence[Environment]) -> list[str]:
    return [k for k in KINDS if any(e.kind == k for e in envs)]
