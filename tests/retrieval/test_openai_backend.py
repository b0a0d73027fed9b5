"""The openai backend against a real HTTP server on 127.0.0.1 that speaks the chat-completions wire
format and serves recorded answers (the paper's published GPT-4o answer among them), failures, nonsense
and slow answers. The fallback is the real offline backend, except in the tests named below, where a stub
that records its calls stands in because only whether it was called matters."""

from __future__ import annotations

import json
import threading
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest

from typetele.retrieval import RetrievalError
from typetele.retrieval.openai_backend import OpenAIConfig, OpenAIRetriever


class FakeEndpoint:
    """A chat-completions endpoint answering from a queue of ``(status, content)``; with ``hold`` set, every
    answer waits for ``release`` (up to 30 s) first, like a model that takes too long."""

    def __init__(self, hold: bool = False) -> None:
        self.replies: list[tuple[int, str | None]] = []
        self.requests: list[dict] = []
        self.headers: list[dict] = []
        self.hold = hold
        self.release = threading.Event()
        self.answered = threading.Event()
        endpoint = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self) -> None:
                length = int(self.headers.get("Content-Length", 0))
                endpoint.requests.append(json.loads(self.rfile.read(length)))
                endpoint.headers.append(dict(self.headers))
                if endpoint.hold:
                    endpoint.release.wait(30)
                status, content = endpoint.replies.pop(0) if endpoint.replies else (500, "no reply queued")
                if status == 200:
                    body = json.dumps({"choices": [{"message": {"role": "assistant", "content": content}}]})
                else:
                    body = content or ""
                data = body.encode()
                try:
                    self.send_response(status)
                    self.send_header("Content-Type", "application/json")
                    self.send_header("Content-Length", str(len(data)))
                    self.end_headers()
                    self.wfile.write(data)
                except OSError:  # the client gave up and closed the connection
                    return
                endpoint.answered.set()

            def log_message(self, *args: object) -> None:
                pass

        self.server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/v1"
        self.thread = threading.Thread(target=self.server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)

    def __enter__(self) -> FakeEndpoint:
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release.set()
        self.server.shutdown()
        self.server.server_close()
        self.thread.join(5)


@pytest.fixture
def endpoint() -> Iterator[FakeEndpoint]:
    with FakeEndpoint() as e:
        yield e


class StubFallback:
    """Stands in for the offline backend where only the fallback path matters."""

    def __init__(self, library) -> None:
        from typetele.retrieval.plan import build_plan

        self._plan = lambda command: build_plan(command, "offline", [("do it", None, "tip_pinch")], library)
        self.calls = 0

    def retrieve(self, command, *, objects=None, image=None):
        self.calls += 1
        return self._plan(command)


def make(library, url, fallback=None, **options):
    config = OpenAIConfig(
        base_url=url, model="gpt-4o", api_key="sk-test", timeout_s=2, retries=2, backoff_s=0.0, **options
    )
    return OpenAIRetriever(library, config, fallback=fallback or StubFallback(library), sleep=lambda s: None)


def test_paper_answer_over_http(library, endpoint, tmp_path, paper_answer, paper_ids):
    endpoint.replies.append((200, paper_answer))
    image = tmp_path / "view.png"
    image.write_bytes(b"\x89PNG\r\n\x1a\nfake")
    plan = make(library, endpoint.url).retrieve(
        "prepare a pancake with tomato sauce", image=image, objects=["pan", "sauce bottle"]
    )
    assert plan.backend == "openai" and not plan.warnings
    assert [(s.left, s.right) for s in plan.steps] == paper_ids
    request = endpoint.requests[0]
    system, user = request["messages"]
    assert system["role"] == "system" and "Three-Finger Load-Bearing Wrap Grasp" in system["content"]
    assert "The task is divided into N steps" in system["content"]
    assert user["content"][0]["text"].startswith("User Command: I want to prepare a pancake")
    assert "Objects in view: pan, sauce bottle" in user["content"][0]["text"]
    assert user["content"][1]["image_url"]["url"].startswith("data:image/png;base64,")
    assert endpoint.headers[0]["Authorization"] == "Bearer sk-test"


def test_json_structured_output(library, endpoint):
    answer = {"steps": [{"description": "lift the box", "left": "Bimanual Squeeze", "right": "Bimanual Squeeze"}]}
    endpoint.replies.append((200, json.dumps(answer)))
    plan = make(library, endpoint.url, response_format="json").retrieve("lift the big box")
    assert [(s.left, s.right) for s in plan.steps] == [("bimanual_squeeze", "bimanual_squeeze")]
    assert endpoint.requests[0]["response_format"]["type"] == "json_schema"


def test_retries_after_server_errors(library, endpoint):
    endpoint.replies += [(503, "busy"), (500, "oops"), (200, "Step 1: Left type: None Right type: Tip Pinch")]
    plan = make(library, endpoint.url).retrieve("pick up the needle")
    assert plan.backend == "openai" and plan.steps[0].right == "tip_pinch"
    assert len(endpoint.requests) == 3


def test_endpoint_down_falls_back_with_warning(library, endpoint):
    endpoint.replies += [(500, "down")] * 3
    fallback = StubFallback(library)
    plan = make(library, endpoint.url, fallback=fallback).retrieve("pick up the needle")
    assert plan.backend == "offline" and fallback.calls == 1
    assert "HTTP 500" in plan.warnings[-1] and "offline" in plan.warnings[-1]


def test_nonsense_answer_falls_back(library, endpoint):
    endpoint.replies.append((200, "As an AI language model I love pancakes."))
    plan = make(library, endpoint.url).retrieve("pick up the needle")
    assert plan.backend == "offline" and "no 'Step k" in plan.warnings[-1]


def test_unreachable_endpoint_falls_back(library):
    import socket

    with socket.socket() as s:  # a port with nobody listening
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    plan = make(library, f"http://127.0.0.1:{port}/v1").retrieve("pick up the needle")
    assert plan.backend == "offline" and "cannot reach" in plan.warnings[-1]


def test_timeout_falls_back(library):
    import socket

    with socket.socket() as server:  # accepts, never answers
        server.bind(("127.0.0.1", 0))
        server.listen(1)
        url = f"http://127.0.0.1:{server.getsockname()[1]}/v1"
        config = OpenAIConfig(base_url=url, timeout_s=0.3, retries=0)
        retriever = OpenAIRetriever(library, config, fallback=StubFallback(library))
        plan = retriever.retrieve("pick up the needle")
    assert plan.backend == "offline" and "after 1 try" in plan.warnings[-1]


def test_bad_config_is_an_error():
    with pytest.raises(RetrievalError, match="base_url"):
        OpenAIConfig(base_url="localhost:8000")
    with pytest.raises(RetrievalError, match="response_format"):
        OpenAIConfig(base_url="http://x", response_format="yaml")


def test_near_miss_ids_are_read_with_a_warning_naming_the_valid_id(library, endpoint):
    endpoint.replies.append((200, "Step 1: pick up the bottle\nLeft type: None\nRight type: thick_cylinder_grip"))
    plan = make(library, endpoint.url).retrieve("pick up the bottle")
    assert plan.backend == "openai" and plan.steps[0].right == "thick_cylinder_grasp"
    assert any("thick_cylinder_grip" in w and "'thick_cylinder_grasp'" in w for w in plan.warnings)


def test_exact_ids_and_names_give_no_warning(library, endpoint):
    endpoint.replies.append((200, "Step 1: pick up the bottle\nLeft type: tip_pinch\nRight type: Thick Cylinder Grasp"))
    plan = make(library, endpoint.url).retrieve("pick up the bottle")
    assert (plan.steps[0].left, plan.steps[0].right) == ("tip_pinch", "thick_cylinder_grasp")
    assert not plan.warnings


def test_mixed_bimanual_answer_gets_the_two_hand_type_on_both_hands(library, endpoint):
    answer = {"steps": [{"description": "open the jar", "left": "Hold and Twist", "right": "Tip Pinch"}]}
    endpoint.replies.append((200, json.dumps(answer)))
    plan = make(library, endpoint.url, response_format="json").retrieve("open the jar")
    assert plan.backend == "openai"
    assert (plan.steps[0].left, plan.steps[0].right) == ("hold_and_twist", "hold_and_twist")
    assert any("hold_and_twist" in w and "tip_pinch" in w and "dropped" in w for w in plan.warnings)


def test_defaults_leave_the_fallback_within_fifteen_seconds():
    config = OpenAIConfig(base_url="http://127.0.0.1:9/v1")
    assert config.timeout_s == 10.0
    assert config.deadline_s < 15.0  # all tries together stop there; the offline plan then takes milliseconds


def test_a_slow_endpoint_is_cut_off_at_the_deadline_and_the_offline_backend_answers(library, offline):
    """The real offline backend answers; the endpoint never got to answer."""
    with FakeEndpoint(hold=True) as slow:
        slow.replies += [(200, "Step 1: Left type: None Right type: Tip Pinch")] * 3
        config = OpenAIConfig(base_url=slow.url, timeout_s=0.4, deadline_s=0.9, retries=5, backoff_s=0.05)
        plan = OpenAIRetriever(library, config, fallback=offline).retrieve("pick up the needle")
        assert plan.backend == "offline" and plan.steps and plan.steps[0].right == "tip_pinch"
        assert "time limit" in plan.warnings[-1] or "timed out" in plan.warnings[-1]
        assert not slow.answered.is_set()  # cut off before the slow answer came
        assert 1 <= len(slow.requests) <= 3  # retries stop at the deadline, not after all 6 tries


def test_client_errors_are_not_retried(library, endpoint):
    endpoint.replies += [(401, '{"error": "bad key"}')] * 3
    fallback = StubFallback(library)
    plan = make(library, endpoint.url, fallback=fallback).retrieve("pick up the needle")
    assert plan.backend == "offline" and "HTTP 401" in plan.warnings[-1]
    assert len(endpoint.requests) == 1


def test_an_answer_with_an_unknown_type_falls_back_to_the_real_offline_backend(library, endpoint, offline):
    endpoint.replies.append((200, "Step 1: Left type: None Right type: Quantum Levitation Grip"))
    plan = make(library, endpoint.url, fallback=offline).retrieve("grab the tennis ball")
    assert plan.backend == "offline" and plan.steps[0].right == "power_sphere_grasp"
    assert "Quantum Levitation Grip" in plan.warnings[-1]
