"""``planargrasp serve`` on localhost: the plan documents, concurrency, errors, a clean stop."""

import http.client
import json
import os
import signal
import subprocess
import sys
import threading
from concurrent.futures import ThreadPoolExecutor

import pytest

from planargrasp.cli.main import main

QUICK = {"resolution": 36, "n_centers": 12, "top": 2, "check_samples": 50, "seed": 3}
WAIT = 120.0  # seconds: a bound on the server's start (kernels load from the cache)


@pytest.fixture(scope="module")
def bottles(mpeg7_dir):
    return sorted(str(p) for p in mpeg7_dir.glob("bottle-*.png"))[:4]


@pytest.fixture(scope="module")
def server(bottles):
    """A server on a free port (``--port 0``), the port read from its first line."""
    pattern = os.path.join(os.path.dirname(bottles[0]), "bottle-0[1-4].png")
    proc = subprocess.Popen(
        [sys.executable, "-m", "planargrasp", "serve", "--class", f"bottle={pattern}"]
        + ["--port", "0", "--no-warm", "--max-body", "2000", "--timeout", "20"],
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
    )
    line: list[str] = []
    reader = threading.Thread(target=lambda: line.append(proc.stderr.readline()), daemon=True)
    reader.start()
    reader.join(WAIT)
    if not line or "serving on" not in line[0]:
        proc.kill()
        pytest.fail(f"the server did not start within {WAIT} s: {line}")
    port = int(line[0].strip().rsplit(":", 1)[1])
    yield proc, port
    if proc.poll() is None:
        proc.kill()
        proc.wait(10)
    proc.stderr.close()  # the pipe's file, or a ResourceWarning when it is collected


def _request(port, method, path, body=None, headers=None):
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=WAIT)
    try:
        data = body if isinstance(body, bytes) or body is None else json.dumps(body).encode()
        conn.request(method, path, body=data, headers=headers or {})
        response = conn.getresponse()
        return response.status, response.getheader("Content-Type"), response.read().decode()
    finally:
        conn.close()


def test_serve_answers_what_plan_json_prints(server, bottles, capsys):
    proc, port = server
    status, kind, text = _request(port, "POST", "/plan", {"class": "bottle", **QUICK})
    assert (status, kind) == (200, "application/json"), text
    flags = [f"--{k.replace('_', '-')}={v}" for k, v in QUICK.items()]
    assert main(["plan", *bottles, "--json", *flags]) == 0
    printed = capsys.readouterr().out
    assert json.loads(text) == json.loads(printed)
    assert text.strip() == printed.strip()  # byte for byte
    status, _, text = _request(port, "GET", "/health")
    assert status == 200 and json.loads(text) == {"status": "ok", "classes": ["bottle"]}


def test_serve_plans_both_grippers_as_plan_does(server, bottles, capsys):
    """``"gripper": "independent,parallel"``: the several-gripper document of ``plan``."""
    proc, port = server
    body = {"class": "bottle", **QUICK, "gripper": "independent,parallel"}
    status, _, text = _request(port, "POST", "/plan", body)
    assert status == 200, text
    flags = [f"--{k.replace('_', '-')}={v}" for k, v in body.items() if k != "class"]
    assert main(["plan", *bottles, "--json", *flags]) == 0
    assert text.strip() == capsys.readouterr().out.strip()
    assert [d["settings"]["gripper"] for d in json.loads(text)["grippers"]] == [
        "independent",
        "parallel",
    ]


def test_serve_concurrent_answers_equal_single_ones(server):
    proc, port = server
    bodies = [
        {"class": "bottle", **QUICK, "gripper": g, "top": t}
        for g in ("independent", "parallel")
        for t in (1, 2)
    ]
    single = [_request(port, "POST", "/plan", b) for b in bodies]
    assert all(s == 200 for s, _, _ in single), single
    with ThreadPoolExecutor(4) as pool:  # 4 clients at once, each body twice
        futures = [pool.submit(_request, port, "POST", "/plan", b) for b in bodies * 2]
        answers = [f.result(timeout=WAIT) for f in futures]
    assert [a[2] for a in answers] == [s[2] for s in single] * 2
    docs = [json.loads(s[2]) for s in single]
    assert [d["settings"]["gripper"] for d in docs] == ["independent"] * 2 + ["parallel"] * 2
    assert [len(d["plans"]) for d in docs] == [1, 2, 1, 2]


@pytest.mark.parametrize(
    ("method", "path", "body", "status", "message"),
    [
        ("POST", "/plan", {"class": "cup"}, 404, "class: expected one of \\['bottle'\\]"),
        ("POST", "/plan", {"top": 2}, 400, "class: expected a class name"),
        ("POST", "/plan", {"class": "bottle", "tip": 1}, 400, "expected keys among"),
        ("POST", "/plan", {"class": "bottle", "top": 0}, 400, "--top: expected an integer"),
        ("POST", "/plan", {"class": "bottle", "top": True}, 400, "top: expected a string"),
        ("POST", "/plan", b"{not json", 400, "expected a JSON object, got invalid JSON"),
        ("POST", "/plan", [1, 2], 400, "expected a JSON object, got list"),
        ("POST", "/plan", b"x" * 2001, 413, "at most 2000 bytes, got 2001"),
        ("POST", "/where", {}, 404, "expected POST /plan"),
        ("GET", "/plan", None, 404, "expected GET /health"),
        ("PUT", "/plan", {}, 405, "expected GET /health or POST /plan, got PUT"),
    ],
)
def test_serve_bad_requests_get_json_errors(server, method, path, body, status, message):
    import re

    proc, port = server
    got, kind, text = _request(port, method, path, body)
    doc = json.loads(text)
    assert (got, kind, doc["status"]) == (status, "application/json", status)
    assert re.search(message, doc["error"]), doc["error"]


def test_serve_without_content_length_is_411(server):
    import socket

    proc, port = server
    with socket.create_connection(("127.0.0.1", port), timeout=WAIT) as sock:
        sock.sendall(b"POST /plan HTTP/1.1\r\nHost: x\r\n\r\n")
        head = sock.recv(4096).decode()
    assert head.startswith("HTTP/1.1 411")


def test_serve_binds_localhost_and_stops_on_sigterm(server):
    proc, port = server
    assert _request(port, "GET", "/health")[0] == 200
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(30) == 128 + signal.SIGTERM
    assert "interrupted (SIGTERM)" in proc.stderr.read()
    with pytest.raises(OSError):
        _request(port, "GET", "/health")


def test_serve_refuses_a_bad_class_option(capsys):
    assert main(["serve", "--class", "nameonly"]) == 2
    assert "--class: expected NAME=GLOB" in capsys.readouterr().err
    assert main(["serve", "--class", "x=/nonexistent/*.png", "--no-warm"]) == 2
    assert "no file matches" in capsys.readouterr().err
    assert main(["serve"]) == 2
    assert "expected at least one --class" in capsys.readouterr().err
