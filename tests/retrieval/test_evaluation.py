from __future__ import annotations

import json
from collections import Counter

import pytest

from typetele.retrieval import RetrievalError, build_plan
from typetele.retrieval.evaluation import judge, load_environments, parse_environment

# The held-out thresholds are the gate (`typetele bench retrieval`, measured: held-out 80.8 / 63.8 %, dev
# 90.5 / 79.0 %, builtin 94.2 / 88.2 % for single / multi). They sit about 4 points under the measured rates:
# room for 4-5 single and 3 multi commands (of 120 and 80) to flip on another CPU, whose encoder may run in
# bfloat16, while a real regression fails; the multi gate is also the written multi-object baseline.
HELDOUT_SINGLE, HELDOUT_MULTI = 0.77, 0.60
DEV_SINGLE, DEV_MULTI = 0.86, 0.75
BUILTIN_SINGLE, BUILTIN_MULTI = 0.90, 0.80


def test_builtin_set_is_like_the_papers(library):
    envs = load_environments(library=library)
    kinds = [e.kind for e in envs]
    assert kinds.count("single") >= 40 and kinds.count("multi") >= 10
    assert len({e.id for e in envs}) == len(envs)
    used = set().union(*(o.suitable for e in envs for o in e.objects))
    assert len(used) >= 28  # nearly every type of the library is needed somewhere


def env(library, objects):
    return parse_environment({"id": "t", "kind": "single", "command": "c", "objects": objects}, library)


def test_judge_rules(library):
    e = env(
        library,
        [
            {"name": "ball", "suitable": ["power_sphere_grasp"]},
            {"name": "bowl", "suitable": ["palm_up_support"], "required": False},
        ],
    )
    ok = build_plan("c", "x", [("a", None, "power_sphere_grasp")], library)
    assert judge(ok, e).success
    missing = build_plan("c", "x", [("a", None, "tip_pinch")], library)
    verdict = judge(missing, e)
    assert not verdict.success and any("ball" in r for r in verdict.reasons)
    sprayed = build_plan("c", "x", [("a", "tip_pinch", "power_sphere_grasp")], library)
    assert not judge(sprayed, e).success
    optional = build_plan("c", "x", [("a", "palm_up_support", "power_sphere_grasp")], library)
    assert judge(optional, e).success


def test_judge_checks_the_hand(library):
    e = env(library, [{"name": "lid", "suitable": ["wide_span_grasp"], "hand": "left"}])
    assert not judge(build_plan("c", "x", [("a", None, "wide_span_grasp")], library), e).success
    assert judge(build_plan("c", "x", [("a", "wide_span_grasp", None)], library), e).success


def test_bad_environment_files(library, tmp_path):
    path = tmp_path / "set.jsonl"
    path.write_text(
        json.dumps(
            {"id": "a", "kind": "single", "command": "c", "objects": [{"name": "x", "suitable": ["no_such_type"]}]}
        )
        + "\n"
    )
    with pytest.raises(RetrievalError, match=r"set.jsonl:1: .*no_such_type"):
        load_environments(path, library)
    path.write_text("{not json\n")
    with pytest.raises(RetrievalError, match="not valid JSON"):
        load_environments(path, library)


def rates(offline, library, name):
    from typetele.retrieval.evaluation import summarise

    envs = load_environments(name, library)
    plans = [(e, offline.retrieve(e.command, objects=list(e.scene) or None)) for e in envs]
    assert all(plan.steps for _, plan in plans)  # every command gets a plan ("Jot down the phone number ...")
    return summarise((e, judge(plan, e)) for e, plan in plans)


def test_dev_set_has_over_200_commands_written_and_spoken(library):
    """The set retrieval is tuned on."""
    envs = load_environments("dev", library)
    assert len(envs) >= 200 and len({e.id for e in envs}) == len(envs)
    groups = Counter((e.kind, e.style) for e in envs)
    assert all(groups[(k, s)] >= 30 for k in ("single", "multi") for s in ("written", "spoken"))


def test_held_out_set_is_frozen_and_apart(library):
    """Written and committed before any tuning; any edit breaks its recorded hash."""
    import hashlib
    from importlib import resources

    from typetele.retrieval.evaluation import HELDOUT_SET, HELDOUT_SHA256

    data = resources.files("typetele.retrieval").joinpath("data", HELDOUT_SET).read_bytes()
    assert hashlib.sha256(data).hexdigest() == HELDOUT_SHA256
    envs = load_environments("heldout", library)
    assert len(envs) >= 200
    groups = Counter((e.kind, e.style) for e in envs)
    assert all(groups[(k, s)] >= 40 for k in ("single", "multi") for s in ("written", "spoken"))
    others = {e.command.lower() for name in ("dev", "builtin") for e in load_environments(name, library)}
    assert not others & {e.command.lower() for e in envs}


def test_summary_per_kind_and_style(library):
    from typetele.retrieval.evaluation import summarise

    e = parse_environment(
        {
            "id": "t",
            "kind": "multi",
            "style": "spoken",
            "command": "c",
            "objects": [{"name": "x", "suitable": ["tip_pinch"]}],
        },
        library,
    )
    ok = build_plan("c", "x", [("a", None, "tip_pinch")], library)
    result = summarise([(e, judge(ok, e))])
    assert result["multi"].passed == result["multi_spoken"].passed == 1 and result["single_written"].total == 0
    with pytest.raises(RetrievalError, match="style"):
        parse_environment(
            {
                **{"id": "t", "kind": "multi", "command": "c"},
                "style": "sung",
                "objects": [{"name": "x", "suitable": ["tip_pinch"]}],
            },
            library,
        )


def test_offline_on_the_held_out_set(offline, library):
    """The gate: the held-out set was never tuned on (the figures are the bench's, as measured)."""
    results = rates(offline, library, "heldout")
    assert results["single"].rate >= HELDOUT_SINGLE
    assert results["multi"].rate >= HELDOUT_MULTI


def test_offline_on_the_dev_and_builtin_sets(offline, library):
    """Guards against regressions on the sets that were tuned on (not targets)."""
    dev = rates(offline, library, "dev")
    assert dev["single"].rate >= DEV_SINGLE and dev["multi"].rate >= DEV_MULTI
    builtin = rates(offline, library, "builtin")
    assert builtin["single"].rate >= BUILTIN_SINGLE and builtin["multi"].rate >= BUILTIN_MULTI
