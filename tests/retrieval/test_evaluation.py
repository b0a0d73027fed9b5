from __future__ import annotations

import json

import pytest

from typetele.retrieval import RetrievalError, build_plan
from typetele.retrieval.evaluation import judge, load_environments, parse_environment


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


def test_offline_meets_the_target_on_the_builtin_set(offline, library):
    from typetele.retrieval.evaluation import summarise

    envs = load_environments(library=library)
    results = summarise((e, judge(offline.retrieve(e.command, objects=list(e.scene) or None), e)) for e in envs)
    # the target: 95% on both kinds
    assert results["single"].rate >= 0.95
    assert results["multi"].rate >= 0.95


def test_dev_set_is_held_out_style(library):
    """A second set, written before tuning, in other phrasings ("could you ...", "I want to ...")."""
    from importlib import resources

    path = resources.files("typetele.retrieval").joinpath("data").joinpath("dev_set.jsonl")
    envs = load_environments(str(path), library)
    kinds = [e.kind for e in envs]
    assert kinds.count("single") >= 30 and kinds.count("multi") >= 12
    builtin = {e.command for e in load_environments(library=library)}
    assert not builtin & {e.command for e in envs}


def test_offline_on_the_dev_set(offline, library):
    """A guard against regressions on the held-out-style set (not a target to tune to)."""
    from importlib import resources

    from typetele.retrieval.evaluation import summarise

    path = resources.files("typetele.retrieval").joinpath("data").joinpath("dev_set.jsonl")
    envs = load_environments(str(path), library)
    results = summarise((e, judge(offline.retrieve(e.command, objects=list(e.scene) or None), e)) for e in envs)
    assert results["single"].rate >= 0.85
    assert results["multi"].rate >= 0.80
