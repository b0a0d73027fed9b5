from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from typetele.cli.main import app


@pytest.fixture(scope="module")
def runner(offline):  # the offline fixture loads the shared model once
    return CliRunner()


def test_retrieve_json(runner):
    result = runner.invoke(app, ["retrieve", "pick up the tennis ball", "--json"])
    assert result.exit_code == 0, result.output
    plan = json.loads(result.stdout.strip().splitlines()[-1])
    assert plan["backend"] == "offline" and plan["command"] == "pick up the tennis ball"
    assert plan["steps"][0]["right"] == "power_sphere_grasp" and plan["steps"][0]["left"] is None


def test_retrieve_text_and_objects(runner):
    result = runner.invoke(app, ["retrieve", "make lunch", "--objects", "frying pan, spatula"])
    assert result.exit_code == 0, result.output
    assert "The task is divided into 2 steps" in result.stdout and "Right type:" in result.stdout


def test_batch_one_plan_per_line_in_order(runner, tmp_path):
    batch = tmp_path / "commands.txt"
    batch.write_text("press the button\n\npick up the coin\nlift the big box with both hands\n")
    result = runner.invoke(app, ["retrieve", "--batch", str(batch)])
    assert result.exit_code == 0, result.output
    plans = [json.loads(line) for line in result.stdout.strip().splitlines()]
    assert [p["command"] for p in plans] == ["press the button", "pick up the coin", "lift the big box with both hands"]
    assert plans[2]["steps"][0]["left"] == plans[2]["steps"][0]["right"] == "bimanual_squeeze"


def test_bad_backend_and_missing_command(runner):
    result = runner.invoke(app, ["retrieve", "x", "--backend", "gpt"])
    assert result.exit_code == 2 and "offline" in result.output
    result = runner.invoke(app, ["retrieve"])
    assert result.exit_code == 2 and "--batch" in result.output


def test_a_command_nothing_can_be_read_from_still_gets_a_plan(runner):
    result = runner.invoke(app, ["retrieve", "hmm", "--json"])
    assert result.exit_code == 0, result.output
    plan = json.loads(result.stdout.strip().splitlines()[-1])
    assert set(plan) == {"command", "backend", "steps"} and len(plan["steps"]) == 1
    assert plan["steps"][0]["right"] or plan["steps"][0]["left"]
    assert "confidence" in plan["steps"][0]["description"]


def test_batch_reports_a_failed_line_and_goes_on(runner, tmp_path, monkeypatch):
    """A real endpoint on 127.0.0.1 answers the needle commands and talks nonsense otherwise; the offline
    fallback cannot load its model, so the nonsense lines fail."""
    import threading
    from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

    class Handler(BaseHTTPRequestHandler):
        def do_POST(self) -> None:
            request = json.loads(self.rfile.read(int(self.headers.get("Content-Length", 0))))
            said = json.dumps(request["messages"][-1]["content"])
            content = "Step 1: Left type: None Right type: Tip Pinch" if "needle" in said else "I like pancakes."
            body = json.dumps({"choices": [{"message": {"role": "assistant", "content": content}}]}).encode()
            self.send_response(200)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args: object) -> None:
            pass

    server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    thread.start()
    try:
        monkeypatch.setenv("TYPETELE_EMBEDDING_MODEL", str(tmp_path / "no_such_model"))
        batch = tmp_path / "commands.txt"
        batch.write_text("pick up the needle\nopen the jar\n\npick up the needle again\n")
        url = f"http://127.0.0.1:{server.server_address[1]}/v1"
        result = runner.invoke(app, ["retrieve", "--batch", str(batch), "--backend", "openai", "--base-url", url])
    finally:
        server.shutdown()
        server.server_close()
        thread.join(5)
    assert result.exit_code == 1
    lines = [json.loads(line) for line in result.stdout.strip().splitlines()]
    assert [line["command"] for line in lines] == ["pick up the needle", "open the jar", "pick up the needle again"]
    assert lines[0]["steps"][0]["right"] == "tip_pinch" and "error" not in lines[0]
    assert lines[1]["steps"] == [] and "no_such_model" in lines[1]["error"] and lines[1]["backend"] == "openai"
    assert lines[2]["steps"][0]["right"] == "tip_pinch"
    assert "1 of 3 commands failed" in result.stderr
