"""The playground's web server: the page, its assets and the JSON API of :mod:`drystone.commands.playground_api`.

Standard library only: a :class:`http.server.ThreadingHTTPServer` (one thread per request, so a slow
request never holds up another) bound to the loopback address by default.  The page and its assets are
the files of ``drystone/playground_static/`` (nothing is fetched from elsewhere; the page works
offline).  Endpoints and their bodies are documented in ``docs/playground.md``.

Rules every request follows:

* errors are JSON ``{"error": "one line naming the problem"}`` with a 4xx status (400 malformed, 403
  a path outside the folder, 404 no such file or endpoint, 405 wrong method, 409 conflict, 411/413
  body length, 415 not JSON, 429 too many plans); an unexpected exception is a 500 with the same
  shape, logged, never a traceback page;
* files are read and written only under the folder the server was started for (:class:`Sandbox`:
  relative ``.json`` paths, no ``..``, no link that leads out);
* POST bodies must be ``application/json`` and the ``Host`` header must name this server, so that
  another web site open in the same browser cannot drive it (no CORS is ever granted);
* a plan ("finish this bridge") runs in its own process (:class:`PlanJobs`, ``python -c``
  :data:`PLAN_WORKER`): the request returns a job id at once, the page polls it, and cancelling ends
  the process.
"""

from __future__ import annotations

import json
import logging
import os
import secrets
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, unquote, urlsplit

from drystone.commands import playground_api as api
from drystone.commands.playground_api import ApiError

log = logging.getLogger(__name__)

MAX_BODY = 8 * 1024 * 1024
"""Largest accepted request body (bytes)."""

MAX_FILE = 8 * 1024 * 1024
"""Largest file the playground opens (bytes)."""

MAX_LISTED = 500
"""Most files ``GET /api/files`` lists."""

MAX_RUNNING_PLANS = 2
"""Plans that may run at once (each in its own process)."""

KEPT_JOBS = 32
"""Finished plan jobs kept for polling (the oldest are forgotten first)."""

PLAN_GRACE = 30.0
"""Seconds a plan process may run past its budget (start-up, replaying the plan) before it is ended."""

_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
          ".css": "text/css; charset=utf-8", ".svg": "image/svg+xml", ".png": "image/png",
          ".ico": "image/x-icon"}
_SKIP_DIRS = {"__pycache__", "node_modules", "site-packages"}
_CSP = ("default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
        "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'")


def static_files() -> dict[str, bytes]:
    """The page's files (``drystone/playground_static/``), name → bytes."""
    folder = resources.files("drystone") / "playground_static"
    out = {}
    for entry in folder.iterdir():
        if entry.is_file() and Path(entry.name).suffix in _TYPES:
            out[entry.name] = entry.read_bytes()
    if "index.html" not in out:  # pragma: no cover - a broken installation
        raise RuntimeError("drystone/playground_static/index.html is missing: reinstall drystone")
    return out


# ---------------------------------------------------------------------------------------- files


class Sandbox:
    """Paths under one folder: the only files the playground reads or writes.

    A path is relative (no leading ``/``, no drive), has no ``..`` part, ends in ``.json`` and, once
    every link is followed, still lies inside the folder.
    """

    def __init__(self, root: str | os.PathLike[str]) -> None:
        self.root = Path(root).resolve()
        if not self.root.is_dir():
            raise NotADirectoryError(f"{root} is not a folder")

    def resolve(self, rel: object) -> Path:
        """The file ``rel`` names inside the folder.

        Raises:
            ApiError: 400 for a path that is not a relative ``.json`` name, 403 for one that leads out.
        """
        if not isinstance(rel, str) or not rel.strip():
            raise ApiError(400, "'path' must be a file name relative to the playground's folder, such as bridge.json")
        if len(rel) > 1000 or "\x00" in rel:
            raise ApiError(400, "'path' is too long or holds a NUL character")
        p = Path(rel)
        if p.is_absolute() or rel.startswith(("/", "\\")) or p.drive or ".." in p.parts or ".." in rel.split("\\"):
            raise ApiError(403, f"path {rel!r} is outside the playground's folder; give a path relative to it, "
                                "without '..'")
        if p.suffix.lower() != ".json":
            raise ApiError(400, f"path {rel!r}: the playground reads and writes .json files only")
        full = (self.root / p).resolve()
        if not full.is_relative_to(self.root):
            raise ApiError(403, f"path {rel!r} leads outside the playground's folder (through a link)")
        return full

    def relative(self, full: Path) -> str:
        """``full`` relative to the folder, with ``/`` separators."""
        return full.relative_to(self.root).as_posix()

    def read(self, rel: object) -> tuple[str, str]:
        """``(relative path, text)`` of a file in the folder.

        Raises:
            ApiError: 400/403 (see :meth:`resolve`), 404 no such file, 413 too large.
        """
        full = self.resolve(rel)
        if not full.is_file():
            raise ApiError(404, f"no file {rel!r} in the playground's folder")
        if full.stat().st_size > MAX_FILE:
            raise ApiError(413, f"{rel!r} is larger than {MAX_FILE // (1024 * 1024)} MiB")
        try:
            return self.relative(full), full.read_text(encoding="utf-8-sig")
        except UnicodeDecodeError:
            raise ApiError(400, f"{rel!r} is not UTF-8 text") from None
        except OSError as exc:
            raise ApiError(403, f"cannot read {rel!r}: {exc.strerror or exc}") from None

    def write(self, rel: object, text: str, overwrite: bool) -> str:
        """Write ``text`` to a file in the folder, atomically (its folders are created); its relative path.

        Raises:
            ApiError: 400/403 (see :meth:`resolve`), 409 the file exists and ``overwrite`` is false.
        """
        from drystone.sim.atomic import write_atomic

        full = self.resolve(rel)
        if full.is_dir():
            raise ApiError(409, f"{rel!r} is a folder; give a file name")
        if full.exists() and not overwrite:
            raise ApiError(409, f"{rel!r} exists; save again with \"overwrite\": true to replace it")
        try:
            full.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(full, text)
        except OSError as exc:
            raise ApiError(403, f"cannot write {rel!r}: {exc.strerror or exc}") from None
        return self.relative(full)

    def listing(self) -> list[str]:
        """The ``.json`` files in the folder (hidden folders and caches skipped; at most
        :data:`MAX_LISTED`, four folders deep), sorted."""
        out: list[str] = []
        for folder, dirs, files in os.walk(self.root):
            here = Path(folder)
            depth = len(here.relative_to(self.root).parts)
            dirs[:] = sorted(d for d in dirs if not d.startswith(".") and d not in _SKIP_DIRS and depth < 4)
            for f in sorted(files):
                if f.lower().endswith(".json") and not f.startswith("."):
                    out.append((here / f).relative_to(self.root).as_posix())
                    if len(out) >= MAX_LISTED:
                        return sorted(out)
        return sorted(out)


# ---------------------------------------------------------------------------------------- plans


PLAN_WORKER = "from drystone.commands.playground_server import plan_worker; plan_worker()"
"""The child process of a plan job: ``python -c PLAN_WORKER`` (nothing of the parent's ``__main__`` is
imported again, whatever script started the server)."""


def plan_worker() -> None:  # pragma: no cover - runs in a child process
    """Read a plan payload (JSON) from standard input, plan, and write ``{"status": "done", "result": ...}``
    or ``{"status": "error", "message": ...}`` to standard output."""
    import sys

    logging.basicConfig(level=logging.WARNING)
    try:
        out = {"status": "done", "result": api.run_plan(json.loads(sys.stdin.read()))}
    except ApiError as exc:
        out = {"status": "error", "message": exc.message}
    except Exception as exc:  # noqa: BLE001 - reported to the page, not raised in a child
        out = {"status": "error", "message": f"the planner failed: {type(exc).__name__}: {exc}"}
    sys.stdout.write(json.dumps(out, allow_nan=False))
    sys.stdout.flush()


@dataclass
class PlanJob:
    """One "finish this bridge" request: its process, status and, when done, its result."""

    id: str
    budget: float
    started: float
    process: subprocess.Popen[bytes] | None = None
    status: str = "running"
    result: dict[str, Any] | None = None
    error: str = ""
    ended: float | None = None
    lock: threading.Lock = field(default_factory=threading.Lock)

    def to_json(self) -> dict[str, Any]:
        """What ``GET /api/plan/ID`` answers."""
        end = self.ended if self.ended is not None else time.monotonic()
        out: dict[str, Any] = {"job": self.id, "status": self.status, "budget": self.budget,
                               "elapsed": round(end - self.started, 3)}
        if self.status == "done" and self.result is not None:
            out |= self.result
        if self.error:
            out["error"] = self.error
        return out


class PlanJobs:
    """Plans running in child processes (``python -c PLAN_WORKER``), polled by id and cancelled by ending
    the process.

    A plan never runs in the server's process: a search holds the interpreter for its whole budget, and
    a process can be ended at once, wherever the search is.
    """

    def __init__(self, max_running: int = MAX_RUNNING_PLANS) -> None:
        self.max_running = max_running
        self._jobs: dict[str, PlanJob] = {}
        self._lock = threading.Lock()

    def start(self, payload: dict[str, Any]) -> PlanJob:
        """Start a plan for a validated payload (:func:`~drystone.commands.playground_api.plan_request`).

        Raises:
            ApiError: 429 when :attr:`max_running` plans are running.
        """
        with self._lock:
            running = [j for j in self._jobs.values() if j.status == "running"]
            if len(running) >= self.max_running:
                raise ApiError(429, f"{len(running)} plans are running; wait for one or cancel it")
            job = PlanJob(secrets.token_hex(8), float(payload["budget"]), time.monotonic())
            self._jobs[job.id] = job
            self._forget_old()
        try:
            job.process = subprocess.Popen([sys.executable, "-c", PLAN_WORKER], stdin=subprocess.PIPE,
                                           stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        except OSError as exc:
            with job.lock:
                job.status, job.error, job.ended = "failed", f"cannot start the planner: {exc}", time.monotonic()
            return job
        data = json.dumps(payload).encode("utf-8")
        threading.Thread(target=self._watch, args=(job, data), daemon=True, name=f"plan-{job.id}").start()
        return job

    def _forget_old(self) -> None:
        done = [j for j in self._jobs.values() if j.status != "running"]
        for j in sorted(done, key=lambda j: j.started)[: max(0, len(done) - KEPT_JOBS)]:
            del self._jobs[j.id]

    def _watch(self, job: PlanJob, data: bytes) -> None:
        proc = job.process
        assert proc is not None
        timed_out = False
        try:
            out, err = proc.communicate(data, timeout=job.budget + PLAN_GRACE)
        except subprocess.TimeoutExpired:
            timed_out = True
            self._end(proc)
            out, err = proc.communicate()
        except (OSError, ValueError):  # the process was ended while its input was written
            self._end(proc)
            out, err = b"", b""
        with job.lock:
            if job.status != "running":
                return
            job.ended = time.monotonic()
            try:
                message = json.loads(out.decode("utf-8")) if out else None
            except (UnicodeDecodeError, json.JSONDecodeError):
                message = None
            if isinstance(message, dict) and message.get("status") == "done":
                job.status, job.result = "done", message["result"]
            elif isinstance(message, dict):
                job.status, job.error = "failed", str(message.get("message", "the planner failed"))
            elif timed_out:
                job.status, job.error = "failed", f"the planner ran past its budget of {job.budget:g} s and was ended"
            else:
                tail = err.decode("utf-8", "replace").strip().splitlines()[-1:] or [""]
                job.status = "failed"
                job.error = f"the planner process ended without a result (exit code {proc.returncode}) {tail[0]}".strip()
                log.warning("playground: plan %s: %s", job.id, err.decode("utf-8", "replace"))

    @staticmethod
    def _end(proc: subprocess.Popen[bytes] | None) -> None:
        if proc is None or proc.poll() is not None:
            return
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:  # pragma: no cover - a process that ignores SIGTERM
            proc.kill()
            proc.wait(5)

    def get(self, job_id: str) -> PlanJob:
        """The job of ``job_id``.

        Raises:
            ApiError: 404 for an unknown (or forgotten) job.
        """
        with self._lock:
            job = self._jobs.get(job_id)
        if job is None:
            raise ApiError(404, f"no plan job {job_id!r} (unknown, or finished long ago)")
        return job

    def cancel(self, job_id: str) -> PlanJob:
        """Cancel a running job (its process is ended); a finished job is left as it is."""
        job = self.get(job_id)
        with job.lock:
            if job.status == "running":
                job.status, job.ended = "cancelled", time.monotonic()
        self._end(job.process)
        return job

    def close(self) -> None:
        """End every running plan."""
        with self._lock:
            jobs = list(self._jobs.values())
        for j in jobs:
            if j.status == "running":
                self.cancel(j.id)


# ---------------------------------------------------------------------------------------- the server


def is_loopback(host: str) -> bool:
    """Whether ``host`` (a name or an address) is this machine's loopback (``localhost``, 127.0.0.0/8, ::1)."""
    import ipaddress

    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


@dataclass(frozen=True)
class Start:
    """What the page opens first: a file of the folder, or a gap of a named setup."""

    path: str | None = None
    setup: str = api.DEFAULT_SETUP
    gap: int | None = None


class PlaygroundServer(ThreadingHTTPServer):
    """The playground: :class:`ThreadingHTTPServer` with the folder, the page and the plan jobs.

    Args:
        address: ``(host, port)``; port 0 picks a free one (:attr:`url` tells which).
        root: the folder whose ``.json`` files the page may open and save.
        start: what the page opens first.
    """

    daemon_threads = True
    allow_reuse_address = True

    def __init__(self, address: tuple[str, int], root: str | os.PathLike[str], start: Start | None = None) -> None:
        self.sandbox = Sandbox(root)
        self.start_with = start or Start()
        self.static = static_files()
        self.jobs = PlanJobs()
        if ":" in address[0]:  # an IPv6 address such as ::1
            self.address_family = socket.AF_INET6
        super().__init__(address, Handler)

    @property
    def url(self) -> str:
        """The page's address."""
        host, port = self.server_address[:2]
        shown = host if isinstance(host, str) else host.decode()
        if ":" in shown:
            shown = f"[{shown}]"
        return f"http://{shown}:{port}/"

    def allowed_hosts(self) -> set[str] | None:
        """Values of the ``Host`` header this server answers on a loopback address (its address,
        ``localhost``); ``None`` (any) when it was bound to another address on purpose."""
        address, port = self.server_address[:2]
        host = address if isinstance(address, str) else address.decode()
        if not is_loopback(host):
            return None
        names = {host, "localhost", "127.0.0.1", "[::1]"}
        if ":" in host:
            names.add(f"[{host}]")
        return {f"{n}:{port}" for n in names} | names

    def server_close(self) -> None:
        """Stop the plans, then close the socket."""
        self.jobs.close()
        super().server_close()


Route = Callable[["Handler", Mapping[str, Any]], tuple[int, Any]]


class Handler(BaseHTTPRequestHandler):
    """One request: routing, JSON bodies, JSON errors."""

    server: PlaygroundServer
    server_version = "drystone-playground"
    sys_version = ""
    protocol_version = "HTTP/1.1"
    disable_nagle_algorithm = True  # headers and body leave at once (no 40 ms wait for a delayed ACK)

    def log_message(self, format: str, *args: Any) -> None:
        log.debug("%s %s", self.address_string(), format % args)

    # ------------------------------------------------------------------ responses
    def _send(self, status: int, body: bytes, ctype: str, extra: Mapping[str, str] | None = None) -> None:
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Content-Security-Policy", _CSP)
        self.send_header("Referrer-Policy", "no-referrer")
        for k, v in (extra or {}).items():
            self.send_header(k, v)
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _json(self, status: int, obj: Any, extra: Mapping[str, str] | None = None) -> None:
        body = json.dumps(obj, separators=(",", ":"), allow_nan=False).encode("utf-8")
        self._send(status, body, "application/json; charset=utf-8", extra)

    def _error(self, status: int, message: str, extra: Mapping[str, str] | None = None) -> None:
        self.close_connection = True  # a body the request may have left unread must not be parsed as a request
        self._json(status, {"error": message, "status": status}, extra)

    def send_error(self, code: int, message: str | None = None, explain: str | None = None) -> None:
        """The base class's errors (bad request lines, unsupported methods) as JSON too."""
        try:
            self.close_connection = True
            self._error(code, message or HTTPStatus(code).phrase)
        except OSError:  # pragma: no cover - the client went away
            pass

    # ------------------------------------------------------------------ dispatch
    def do_GET(self) -> None:
        self._dispatch("GET")

    def do_HEAD(self) -> None:
        self._dispatch("GET")

    def do_POST(self) -> None:
        self._dispatch("POST")

    def do_DELETE(self) -> None:
        self._dispatch("DELETE")

    def do_PUT(self) -> None:
        self._dispatch("PUT")

    def do_PATCH(self) -> None:
        self._dispatch("PATCH")

    def do_OPTIONS(self) -> None:
        self._dispatch("OPTIONS")

    def _dispatch(self, method: str) -> None:
        try:
            allowed = self.server.allowed_hosts()
            if allowed is not None and self.headers.get("Host", "") not in allowed:
                raise ApiError(403, f"this server answers requests for {self.server.url} only "
                                    f"(Host {self.headers.get('Host', '')!r})")
            url = urlsplit(self.path)
            path = unquote(url.path)
            if method == "GET" and not path.startswith("/api/"):
                self._static(path)
                return
            route, params = self._route(method, path)
            query = {k: v[-1] for k, v in parse_qs(url.query, keep_blank_values=True).items()}
            body = self._body() if method == "POST" else {}
            status, obj = route(self, {**query, **params, "body": body})
            self._json(status, obj)
        except ApiError as exc:
            extra = {"Allow": exc.allow} if isinstance(exc, _MethodError) else None
            self._error(exc.status, exc.message, extra)
        except Exception as exc:
            log.exception("playground: %s %s failed", method, self.path)
            self._error(500, f"internal error: {type(exc).__name__}: {exc}")

    def _route(self, method: str, path: str) -> tuple[Route, dict[str, str]]:
        parts = [p for p in path.split("/") if p][1:]  # after "api"
        key = "/".join(parts)
        params: dict[str, str] = {}
        if len(parts) >= 2 and parts[0] == "plan":
            params["job"] = parts[1]
            key = "plan/ID" + ("/" + "/".join(parts[2:]) if len(parts) > 2 else "")
        methods = ROUTES.get(key)
        if methods is None:
            raise ApiError(404, f"no such endpoint: {method} {path} (see docs/playground.md)")
        route = methods.get(method)
        if route is None:
            raise _MethodError(sorted(methods), f"{method} {path}: use {' or '.join(sorted(methods))}")
        return route, params

    def _body(self) -> dict[str, Any]:
        ctype = self.headers.get("Content-Type", "").split(";")[0].strip().lower()
        length = self.headers.get("Content-Length")
        if length is None:
            raise ApiError(411, "a POST needs a Content-Length header")
        try:
            n = int(length)
        except ValueError:
            raise ApiError(400, f"bad Content-Length {length!r}") from None
        if n < 0 or n > MAX_BODY:
            self.close_connection = True
            raise ApiError(413, f"the request body is larger than {MAX_BODY // (1024 * 1024)} MiB")
        raw = self.rfile.read(n)
        if ctype != "application/json":
            raise ApiError(415, f"the request body must be application/json, got {ctype or 'no Content-Type'}")
        try:
            data = json.loads(raw.decode("utf-8") or "{}")
        except UnicodeDecodeError:
            raise ApiError(400, "the request body is not UTF-8") from None
        except json.JSONDecodeError as exc:
            raise ApiError(400, f"the request body is not valid JSON: {exc.msg} at line {exc.lineno} "
                                f"column {exc.colno}") from None
        except RecursionError:
            raise ApiError(400, "the request body is nested too deeply") from None
        if not isinstance(data, dict):
            raise ApiError(400, "the request body must be a JSON object")
        return data

    def _static(self, path: str) -> None:
        name = "index.html" if path in ("/", "/index.html") else path.removeprefix("/static/")
        if path != "/" and not path.startswith("/static/") and path != "/index.html":
            raise ApiError(404, f"no such page: {path}")
        data = self.server.static.get(name)
        if data is None:
            raise ApiError(404, f"no such file: {path}")
        self._send(200, data, _TYPES[Path(name).suffix])


class _MethodError(ApiError):
    def __init__(self, allow: list[str], message: str) -> None:
        super().__init__(405, message)
        self.allow = ", ".join(allow)


# ---------------------------------------------------------------------------------------- routes


def _info(h: Handler, p: Mapping[str, Any]) -> tuple[int, Any]:
    from drystone import __version__

    st = h.server.start_with
    start: dict[str, Any] = {"path": st.path} if st.path else {"setup": st.setup, "gap": st.gap}
    return 200, {"version": __version__, "root": str(h.server.sandbox.root), "start": start,
                 "max_plan_budget": api.MAX_PLAN_BUDGET, "default_plan_budget": api.DEFAULT_PLAN_BUDGET}


def _setups(h: Handler, p: Mapping[str, Any]) -> tuple[int, Any]:
    return 200, api.setups()


def _new(h: Handler, p: Mapping[str, Any]) -> tuple[int, Any]:
    setup = p.get("setup") or api.DEFAULT_SETUP
    gap_text = p.get("gap")
    gap: int | None = None
    if gap_text not in (None, ""):
        try:
            gap = int(str(gap_text))
        except ValueError:
            raise ApiError(400, f"gap must be an integer, got {gap_text!r}") from None
    return 200, api.new_session(str(setup), gap)


def _files(h: Handler, p: Mapping[str, Any]) -> tuple[int, Any]:
    return 200, {"root": str(h.server.sandbox.root), "files": h.server.sandbox.listing()}


def _open_get(h: Handler, p: Mapping[str, Any]) -> tuple[int, Any]:
    rel, text = h.server.sandbox.read(p.get("path"))
    return 200, api.open_text(text, rel) | {"path": rel}


def _open_post(h: Handler, p: Mapping[str, Any]) -> tuple[int, Any]:
    body = p["body"]
    if "path" in body:
        return _open_get(h, {"path": body["path"]})
    text = body.get("text")
    if not isinstance(text, str):
        raise ApiError(400, "give 'path' (a file of the playground's folder) or 'text' (a file's content)")
    name = body.get("name", "")
    return 200, api.open_text(text, name if isinstance(name, str) else "")


def _save(h: Handler, p: Mapping[str, Any]) -> tuple[int, Any]:
    body = p["body"]
    overwrite = body.get("overwrite", False)
    if not isinstance(overwrite, bool):
        raise ApiError(400, "'overwrite' must be true or false")
    h.server.sandbox.resolve(body.get("path"))  # a bad path fails before the document is checked
    text, summary = api.document_text(body.get("kind"), body.get("document"))
    rel = h.server.sandbox.write(body.get("path"), text, overwrite)
    return 200, {"path": rel, "bytes": len(text.encode("utf-8"))} | summary


def _act(h: Handler, p: Mapping[str, Any]) -> tuple[int, Any]:
    return 200, api.act(p["body"])


def _mask(h: Handler, p: Mapping[str, Any]) -> tuple[int, Any]:
    return 200, api.mask(p["body"])


def _plan(h: Handler, p: Mapping[str, Any]) -> tuple[int, Any]:
    payload = api.plan_request(p["body"])
    job = h.server.jobs.start(payload)
    return 202, job.to_json()


def _plan_get(h: Handler, p: Mapping[str, Any]) -> tuple[int, Any]:
    return 200, h.server.jobs.get(str(p["job"])).to_json()


def _plan_cancel(h: Handler, p: Mapping[str, Any]) -> tuple[int, Any]:
    return 200, h.server.jobs.cancel(str(p["job"])).to_json()


ROUTES: dict[str, dict[str, Route]] = {
    "info": {"GET": _info},
    "setups": {"GET": _setups},
    "new": {"GET": _new},
    "files": {"GET": _files},
    "open": {"GET": _open_get, "POST": _open_post},
    "save": {"POST": _save},
    "act": {"POST": _act},
    "mask": {"POST": _mask},
    "plan": {"POST": _plan},
    "plan/ID": {"GET": _plan_get, "DELETE": _plan_cancel},
    "plan/ID/cancel": {"POST": _plan_cancel},
}
"""Endpoint (after ``/api/``) → method → handler (``docs/playground.md`` documents each)."""


def serve(host: str = "127.0.0.1", port: int = 8765, root: str | os.PathLike[str] = ".",
          start: Start | None = None) -> PlaygroundServer:
    """A playground server bound to ``(host, port)`` for the folder ``root`` (not yet serving: call
    ``serve_forever``, in a thread for tests).

    Raises:
        OSError: the address is in use or cannot be bound.
        NotADirectoryError: ``root`` is not a folder.
    """
    return PlaygroundServer((host, port), root, start)


__all__ = ["MAX_BODY", "MAX_RUNNING_PLANS", "PLAN_WORKER", "ROUTES", "PlanJob", "PlanJobs", "PlaygroundServer", "Sandbox",
           "Start", "is_loopback", "plan_worker", "serve", "static_files"]
