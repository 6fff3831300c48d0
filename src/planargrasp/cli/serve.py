"""``planargrasp serve``: a warm planning service on localhost, JSON in and out.

A robot's planning call should pay only for the computation: the server loads its classes once
(``--class NAME=GLOB`` of silhouettes, or ``NAME=FILE.npz`` saved by ``fit --save``), keeps the
compiled kernels warm (one plan per class at start-up, ``--no-warm`` skips it) and answers

* ``POST /plan`` with a JSON object: ``class`` (a preloaded name; required) and any of
  ``gripper``, ``metric``, ``top``, ``mu``, ``variance``, ``resolution``, ``n_centers``,
  ``check_samples``, ``seed``, ``friction``, ``target`` -- the values the options of the same
  name of ``plan`` take (``n_centers`` is ``--n-centers``). The answer is the document that
  ``planargrasp plan IMAGES --json`` prints for those options (schema 2), byte for byte;
* ``GET /health``: ``{"status": "ok", "classes": [...]}``.

Errors are JSON ``{"error": MESSAGE, "status": CODE}``: 400 for a body that is not a JSON object,
an unknown key or a value ``plan`` refuses (its own message), 404 for an unknown path or class,
405 for another method, 411 without a Content-Length, 413 for a body over ``--max-body``
bytes, 500 for a failure of the server's own. A connection that sends nothing for
``--timeout`` seconds is closed.

The server is the standard library's `http.server.ThreadingHTTPServer`: no new dependency, one
thread per connection, so health checks and errors answer while a plan is computed. Plans are
computed one at a time (a lock): the kernels already use the machine's cores, and one
computation at a time keeps each answer equal to the single-request one. It binds to
127.0.0.1 unless ``--host`` says otherwise, and stops cleanly on SIGINT or SIGTERM (the open
socket closed, exit status 130 or 143).
"""

from __future__ import annotations

import argparse
import io
import json
import sys
import threading
from typing import Any

from planargrasp.errors import InputError

__all__: list[str] = []  # the ``serve`` subcommand (add_parser)

MAX_BODY = 65536  # bytes; a planning request is a few hundred
REQUEST_KEYS: dict[str, str] = {
    "gripper": "--gripper",
    "metric": "--metric",
    "top": "--top",
    "mu": "--mu",
    "variance": "--variance",
    "resolution": "--resolution",
    "n_centers": "--n-centers",
    "check_samples": "--check-samples",
    "seed": "--seed",
    "friction": "--friction",
    "target": "--target",
}


class _ThreadOutput(io.TextIOBase):
    """``sys.stdout``/``sys.stderr`` while serving: what a request's thread prints goes to that
    request's buffer (`capture`), everything else to the stream it replaced."""

    def __init__(self, stream) -> None:
        self._stream = stream
        self._local = threading.local()

    def write(self, text: str) -> int:
        buffer = getattr(self._local, "buffer", None)
        return (buffer or self._stream).write(text)

    def flush(self) -> None:
        if getattr(self._local, "buffer", None) is None:
            self._stream.flush()

    def capture(self, buffer: io.StringIO | None) -> None:
        self._local.buffer = buffer


class _RequestParser(argparse.ArgumentParser):
    """The ``plan`` options of a request: a refused value is an `InputError` (status 400)."""

    def error(self, message: str) -> None:
        raise InputError(message)


def _plan_parser() -> argparse.ArgumentParser:
    from planargrasp.cli import plan

    parser = _RequestParser(prog="planargrasp", add_help=False)
    plan.add_parser(parser.add_subparsers(dest="command", parser_class=_RequestParser))
    return parser


class _Classes:
    """The preloaded classes: name -> (the ``plan`` arguments naming its files, its shapes)."""

    def __init__(self, specs: list[str], parser: argparse.ArgumentParser) -> None:
        import glob

        from planargrasp.cli import plan

        self.parser = parser
        self.loaded: dict[str, tuple[list[str], tuple[list, list[str]]]] = {}
        for spec in specs:
            name, sep, pattern = spec.partition("=")
            if not sep or not name or not pattern:
                raise InputError(
                    f"expected NAME=GLOB or NAME=FILE.npz, got {spec!r}", source="--class"
                )
            if name in self.loaded:
                raise InputError(
                    f"expected distinct class names, got {name!r} twice", source="--class"
                )
            if pattern.endswith(".npz"):
                files = ["--shapes", pattern]
            else:
                files = sorted(glob.glob(pattern))
                if not files:
                    raise InputError(
                        f"no file matches {pattern!r} (class {name})", source="--class"
                    )
            args = parser.parse_args(["plan", *files])
            self.loaded[name] = (files, plan._class_from_args(args))

    def arguments(self, body: dict[str, Any]) -> argparse.Namespace:
        """The parsed ``plan --json`` options of a request (InputError for a bad one)."""
        unknown = sorted(set(body) - {"class", *REQUEST_KEYS})
        if unknown:
            raise InputError(
                f"expected keys among {['class', *REQUEST_KEYS]}, got {unknown}", source="request"
            )
        name = body.get("class")
        if not isinstance(name, str):
            raise InputError(f"expected a class name (a string), got {name!r}", source="class")
        if name not in self.loaded:
            raise KeyError(name)
        files, stored = self.loaded[name]
        argv = ["plan", *files, "--json"]
        for key, flag in REQUEST_KEYS.items():
            value = body.get(key)
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, str | int | float):
                raise InputError(f"expected a string or a number, got {value!r}", source=key)
            argv += [f"{flag}={value}"]
        args = self.parser.parse_args(argv)
        args.preloaded = stored
        args.invocation = "planargrasp serve"
        return args


def _handler_class(classes: _Classes, *, max_body: int, timeout: float):
    from http.server import BaseHTTPRequestHandler

    from planargrasp.cli import plan

    lock = threading.Lock()

    def plan_document(body: dict[str, Any]) -> str:
        """The ``plan --json`` document of a request, computed under the lock."""
        args = classes.arguments(body)
        out = io.StringIO()
        with lock:
            sys.stdout.capture(out)
            sys.stderr.capture(io.StringIO())  # warnings: also in the document's list
            try:
                plan._cmd_plan(args)
            finally:
                sys.stdout.capture(None)
                sys.stderr.capture(None)
        return out.getvalue().strip()

    class Handler(BaseHTTPRequestHandler):
        server_version = "planargrasp"
        protocol_version = "HTTP/1.1"

        def setup(self) -> None:
            self.timeout = timeout  # the socket's timeout: a silent client is dropped
            super().setup()

        def log_message(self, format: str, *args: Any) -> None:  # quiet: no line per request
            pass

        def _send(self, status: int, text: str) -> None:
            data = text.encode() + b"\n"
            self.send_response(status)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

        def _error(self, status: int, message: str) -> None:
            self._send(status, json.dumps({"error": message, "status": status}))

        def do_GET(self) -> None:
            if self.path.rstrip("/") == "/health":
                self._send(200, json.dumps({"status": "ok", "classes": sorted(classes.loaded)}))
            else:
                self._error(404, f"expected GET /health or POST /plan, got GET {self.path}")

        def do_POST(self) -> None:
            if self.path.rstrip("/") != "/plan":
                self._error(404, f"expected POST /plan, got POST {self.path}")
                return
            length = self.headers.get("Content-Length")
            if length is None or not length.isdigit():
                self.close_connection = True
                self._error(411, "expected a Content-Length header")
                return
            if int(length) > max_body:
                self.close_connection = True  # the body is not read
                self._error(413, f"expected a body of at most {max_body} bytes, got {length}")
                return
            try:
                body = json.loads(self.rfile.read(int(length)) or b"null")
            except (UnicodeDecodeError, json.JSONDecodeError) as exc:
                self._error(400, f"expected a JSON object, got invalid JSON ({exc})")
                return
            if not isinstance(body, dict):
                self._error(400, f"expected a JSON object, got {type(body).__name__}")
                return
            try:
                status, text = 200, plan_document(body)
            except KeyError as exc:
                status = 404
                text = json.dumps(
                    {
                        "error": f"class: expected one of {sorted(classes.loaded)}, got {exc}",
                        "status": status,
                    }
                )
            except InputError as exc:
                status, text = 400, json.dumps({"error": str(exc), "status": 400})
            except Exception as exc:  # the server's own failure: the message, no traceback
                status = 500
                text = json.dumps({"error": f"{type(exc).__name__}: {exc}", "status": 500})
            self._send(status, text)

        def do_PUT(self) -> None:
            self._error(405, f"expected GET /health or POST /plan, got PUT {self.path}")

        do_DELETE = do_PATCH = do_PUT

    return Handler, plan_document


def _cmd_serve(args: argparse.Namespace) -> int:
    from http.server import ThreadingHTTPServer

    if not args.classes:
        raise InputError("expected at least one --class NAME=GLOB", source="--class")
    classes = _Classes(args.classes, _plan_parser())
    stdout, stderr = sys.stdout, sys.stderr
    sys.stdout, sys.stderr = _ThreadOutput(stdout), _ThreadOutput(stderr)
    try:
        handler, plan_document = _handler_class(
            classes, max_body=args.max_body, timeout=args.timeout
        )
        if args.warm:  # compile or load the kernels before the first request
            for name in classes.loaded:
                plan_document({"class": name, "top": 1})
        server = ThreadingHTTPServer((args.host, args.port), handler)
        server.daemon_threads = True
        try:
            host, port = server.server_address[:2]
            print(f"planargrasp: serving on http://{host}:{port}", file=stderr, flush=True)
            server.serve_forever(poll_interval=0.2)
        finally:
            server.server_close()
    finally:
        sys.stdout, sys.stderr = stdout, stderr
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``serve`` on the subcommand parsers ``sub``."""
    from planargrasp.cli._args import float_arg, int_arg

    p = sub.add_parser(
        "serve",
        help="a warm planning service on localhost (HTTP, JSON in and out)",
        description="Load classes once and answer planning requests over HTTP: POST /plan "
        'with {"class": NAME, "gripper": ..., "metric": ..., "top": ...} answers the '
        "document 'plan --json' prints; GET /health lists the classes. Errors are JSON "
        "with a 4xx status. Stops on SIGINT or SIGTERM.",
        epilog="exit status: 0 not returned (the service runs until a signal); 2 usage or "
        "input error (bad option, a class whose files cannot be read, an address in use); 130 "
        "stopped by SIGINT, 143 by SIGTERM, 129 by SIGHUP (the socket closed)",
    )
    p.add_argument(
        "--class",
        dest="classes",
        action="append",
        default=[],
        metavar="NAME=GLOB",
        help="a class to preload: NAME=GLOB of silhouettes, or NAME=FILE.npz saved by "
        "'fit --save' (repeat for more classes)",
    )
    p.add_argument("--host", default="127.0.0.1", help="address to bind")
    p.add_argument(
        "--port",
        type=int_arg("--port", minimum=0, maximum=65535),
        default=8765,
        help="port to bind; 0 picks a free one (printed)",
    )
    p.add_argument(
        "--max-body",
        type=int_arg("--max-body", minimum=1),
        default=MAX_BODY,
        help="largest request body in bytes",
    )
    p.add_argument(
        "--timeout",
        type=float_arg("--timeout", minimum=0.0, strict=True),
        default=30.0,
        help="seconds a connection may stay silent",
    )
    p.add_argument(
        "--no-warm",
        dest="warm",
        action="store_false",
        help="skip the warm-up plan of each class at start-up",
    )
    p.set_defaults(func=_cmd_serve)
