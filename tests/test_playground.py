"""``drystone playground``: the JSON API (every endpoint, bad inputs, path traversal), the plan jobs, the
command line, and the page itself in headless Chromium.

The server runs in a thread of the test process on a free loopback port; requests go through
``urllib``.  The browser test drives Debian's ``chromium`` with Playwright (``executable_path``; the
browser Playwright would download cannot be fetched here) and is skipped, with the reason, where
either is missing.
"""

from __future__ import annotations

import contextlib
import http.client
import io
import json
import os
import shutil
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from drystone.cli import main
from drystone.commands import playground_api as api
from drystone.commands.playground_server import PlaygroundServer, serve, static_files
from drystone.game import replay
from drystone.sim import lattice, parse_episode, parse_structure, verdict

ROOT = Path(__file__).resolve().parents[1]

# the linkh-hexagon-linkh arch of gap 3 (tasks.layouts.KNOWN_RECIPES[3]): (shape, k, support side j, new side i),
# each against the previous block, the first against ground 1
ARCH3 = (("linkh", 0, 0, 1), ("hexagon", 1, 0, 0), ("linkh", 1, 0, 0))


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("playground")
    shutil.copy(ROOT / "examples" / "arch-links-gap3.json", root / "arch.json")
    (root / "episodes").mkdir()
    shutil.copy(ROOT / "examples" / "episodes" / "arch-gap3.json", root / "episodes" / "arch-gap3.json")
    (root / ".hidden").mkdir()
    (root / ".hidden" / "secret.json").write_text("{}")
    (root / "notes.txt").write_text("not json")
    return root


@pytest.fixture(scope="module")
def server(folder: Path) -> Iterator[PlaygroundServer]:
    srv = serve("127.0.0.1", 0, folder)
    thread = threading.Thread(target=srv.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    thread.start()
    yield srv
    srv.shutdown()
    srv.server_close()
    thread.join(5)


def call(srv: PlaygroundServer, method: str, path: str, body: Any = None, *, raw: bytes | None = None,
         headers: dict[str, str] | None = None, timeout: float = 60) -> tuple[int, Any]:
    """``(status, decoded JSON)`` of one request (errors included)."""
    data = raw if raw is not None else (None if body is None else json.dumps(body).encode())
    req = urllib.request.Request(srv.url.rstrip("/") + path, data=data, method=method)
    if data is not None:
        req.add_header("Content-Type", "application/json")
    for k, v in (headers or {}).items():
        req.add_header(k, v)
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


def ok(srv: PlaygroundServer, method: str, path: str, body: Any = None) -> Any:
    status, data = call(srv, method, path, body)
    assert status in (200, 202), data
    return data


def new(srv: PlaygroundServer, setup: str = "exp5.3", gap: int = 3) -> dict[str, Any]:
    return ok(srv, "GET", f"/api/new?setup={setup}&gap={gap}")  # type: ignore[no-any-return]


def arch_frames(srv: PlaygroundServer) -> list[dict[str, Any]]:
    """Frames 0..3 of the gap-3 arch built through ``/api/act`` (robots alternate, each holds its block)."""
    frames = [new(srv)["frames"][0]]
    for step, (shape, k, j, i) in enumerate(ARCH3, start=1):
        f = frames[-1]
        support = 1 if step == 1 else len(f["structure"]["grounds"]) + len(f["structure"]["blocks"]) - 1
        action = {"robot": f["next_robot"], "place": {"shape": shape, "support": support, "support_side": j,
                                                      "new_side": i, "k": k}, "hold": True}
        frames.append(ok(srv, "POST", "/api/act", {"structure": f["structure"], "action": action, "step": step,
                                                   "status": f["outcome"]})["frame"])
    return frames


def check_json(path: Path) -> dict[str, Any]:
    """What ``drystone check --json PATH`` prints."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["check", "--json", str(path)]) == 0
    return json.loads(out.getvalue())  # type: ignore[no-any-return]


# ---------------------------------------------------------------------------------------- the page


def test_the_page_is_offline_and_small(server: PlaygroundServer) -> None:
    files = static_files()
    assert {"index.html", "playground.js", "playground.css"} <= set(files)
    assert sum(len(b) for b in files.values()) <= 1_000_000  # the aim: page weight <= 1 MB
    with urllib.request.urlopen(server.url, timeout=30) as r:
        page = r.read().decode()
        assert r.headers["Content-Type"].startswith("text/html")
        assert "default-src 'none'" in r.headers["Content-Security-Policy"]
    assert '<script src="/static/playground.js">' in page
    for name, data in files.items():
        with urllib.request.urlopen(server.url + "static/" + name, timeout=30) as r:
            assert r.read() == data
        text = data.decode()
        # no CDN, no web font, no other site: the only address is the SVG namespace
        urls = {u for u in text.replace("'", '"').split('"') if u.startswith(("http://", "https://", "//"))}
        assert urls <= {"http://www.w3.org/2000/svg"}, (name, urls)
    assert call(server, "GET", "/static/nothing.js")[0] == 404
    assert call(server, "GET", "/static/../pyproject.toml")[0] == 404
    assert call(server, "GET", "/elsewhere")[0] == 404


def test_info_setups_and_a_new_gap(server: PlaygroundServer, folder: Path) -> None:
    info = ok(server, "GET", "/api/info")
    assert info["root"] == str(folder.resolve()) and info["start"]["setup"] == "exp5.3"
    names = [s["name"] for s in ok(server, "GET", "/api/setups")["setups"]]
    assert names[:4] == ["quick", "exp5.1", "exp5.2", "exp5.3"]
    d = new(server, "exp5.2", 5)
    assert d["kind"] == "setup"
    assert d["context"] == {"setup": "exp5.2", "gap": 5, "blocks": ["hexagon"], "mode": "any", "max_blocks": 15,
                            "start_ground": 1, "remove_colliding": True}
    assert [p["name"] for p in d["palette"]] == ["hexagon"] and len(d["palette"][0]["sides"]) == 6
    f = d["frames"][0]
    assert f["index"] == 0 and f["outcome"] == "ok" and f["next_robot"] == 0
    assert f["verdict"] == verdict(parse_structure(f["structure"]))
    assert (f["verdict"]["stable"], f["verdict"]["connected"]) == (True, False)
    assert len(d["style"]["cmap"]) == 11 and d["style"]["robots"][0].startswith("#")


@pytest.mark.parametrize(("query", "words"), [
    ("setup=exp9&gap=3", "unknown setup"),
    ("setup=exp5.3&gap=40", "gap must be in 1..19"),
    ("setup=exp5.3&gap=three", "gap must be an integer"),
])
def test_a_new_gap_with_bad_inputs(server: PlaygroundServer, query: str, words: str) -> None:
    status, data = call(server, "GET", f"/api/new?{query}")
    assert status == 400 and words in data["error"]


# ---------------------------------------------------------------------------------------- acting


def test_the_arch_is_built_by_the_rules_and_its_verdict_is_drystone_check(server: PlaygroundServer,
                                                                         tmp_path: Path) -> None:
    frames = arch_frames(server)
    assert [f["event"] for f in frames[1:]] == ["placed", "placed", "success"]
    assert [f["outcome"] for f in frames] == ["ok", "ok", "ok", "success"]
    assert [f["next_robot"] for f in frames[:3]] == [0, 1, 0]
    assert frames[1]["caption"] == "step 1: robot 0 places linkh at (28, 0) and holds it"
    assert frames[3]["caption"].endswith("success: the structure stands on its own")
    held = frames[2]
    assert [b.get("held_by") for b in held["structure"]["blocks"]] == [0, 1]
    assert {r["robot"] for r in held["verdict"]["robots"]} == {0, 1}
    assert all(b.get("held_by") is None for b in frames[3]["structure"]["blocks"])  # a success lets go
    for f in frames:
        path = tmp_path / f"frame{f['index']}.json"
        path.write_text(json.dumps(f["structure"]))
        assert f["verdict"] == check_json(path)
    # the episode of these actions replays, by the episode replay, to the same states
    spec = parse_episode({"format": "drystone.episode/1",
                          "setup": {k: frames[0]["structure"][k] for k in ("grid", "physics", "grounds")},
                          "actions": [f["action"] for f in frames[1:]]})
    rep = replay(spec)
    assert rep.success
    assert [api.view(fr)["structure"] for fr in rep.frames] == [f["structure"] for f in frames]


def test_release_stay_and_the_failures_of_the_rules(server: PlaygroundServer) -> None:
    f0 = new(server, "exp5.3", 3)["frames"][0]
    # a hexagon in the air, held by robot 0: it stands only while held
    cells = (np.array(api.catalogue("hexagon").cells) + [20, 6, 0]).tolist()
    step = {"structure": f0["structure"], "step": 1, "status": "ok",
            "action": {"robot": 0, "place": {"shape": "hexagon", "cells": cells}, "hold": True}}
    f1 = ok(server, "POST", "/api/act", step)["frame"]
    assert f1["event"] == "placed" and f1["verdict"]["stable"] is True
    assert f1["verdict"]["robots"][0]["force"] == [0.0, 6.0]
    assert any(a["robot"] and a["kind"] == "robot" for a in f1["scene"]["arrows"])
    stay = ok(server, "POST", "/api/act", {"structure": f1["structure"], "step": 2,
                                           "action": {"robot": 1, "stay": True}})["frame"]
    assert stay["event"] == "stayed" and stay["structure"] == f1["structure"]
    fell = ok(server, "POST", "/api/act", {"structure": f1["structure"], "step": 2,
                                           "action": {"robot": 0, "release": True}})["frame"]
    assert (fell["event"], fell["outcome"]) == ("unstable_release", "failure")
    assert fell["message"] == "robot 0 cannot let go of block 0: the structure falls"
    assert fell["verdict"]["stable"] is False and fell["verdict"]["failure_points"]
    assert fell["scene"]["failures"] and not fell["scene"]["arrows"]
    # a failure ends the episode: no action after it
    status, data = call(server, "POST", "/api/act", {"structure": fell["structure"], "step": 3, "status": "failure",
                                                     "action": {"robot": 1, "stay": True}})
    assert status == 409 and "undo" in data["error"]
    # a block let go of in the air falls; a block on another collides (and is outlined as the attempt)
    unheld = dict(step, action={**step["action"], "hold": False})
    assert ok(server, "POST", "/api/act", unheld)["frame"]["event"] == "falls_unheld"
    hit = ok(server, "POST", "/api/act", {**step, "structure": f1["structure"], "step": 2,
                                          "action": {"robot": 1, "place": {"shape": "hexagon", "cells": cells}}})
    assert hit["frame"]["event"] == "collision" and hit["frame"]["message"].endswith("collides with block 0")
    assert hit["frame"]["scene"]["intents"][0]["robot"] == 1


@pytest.mark.parametrize(("body", "words"), [
    ({"structure": None}, "'structure' must be a drystone.structure/1 object"),
    ({"structure": {"format": "drystone.structure/1", "grid": [5]}}, "'grid' must be [W, H]"),
    ({"action": {"robot": 0, "stay": True}, "step": 0}, "'step' must be the number of the action"),
    ({"action": {"robot": 0, "stay": True}, "status": "done"}, "'status' must be 'ok', 'success' or 'failure'"),
    ({"action": "stay"}, "'action' must be an object"),
    ({"action": {"robot": 5, "stay": True}}, "robot 5 does not exist"),
    ({"action": {"robot": 0, "jump": True}}, "unknown key 'jump'"),
    ({"action": {"robot": 0, "place": {"shape": "cube", "cells": [[1, 1, 0]]}}}, "unknown shape"),
    ({"action": {"robot": 0, "place": {"shape": "hexagon", "cells": [[1, 1, 0]]}}}, "do not form a 'hexagon'"),
    ({"action": {"robot": 0, "place": {"shape": "hexagon", "support": 1, "support_side": 7, "new_side": 0, "k": 0}}},
     "side(s) of orientation 3"),
    ({"action": {"robot": 0, "place": {"shape": "hexagon", "support": 9, "support_side": 0, "new_side": 0, "k": 0}}},
     "element 9 does not exist"),
    ({"action": {"robot": 0, "place": {"shape": "hexagon", "support": 1, "support_side": 0, "k": 0}}},
     "needs an integer 'new_side'"),
])
def test_act_with_bad_inputs(server: PlaygroundServer, body: dict[str, Any], words: str) -> None:
    base = new(server)["frames"][0]["structure"]
    status, data = call(server, "POST", "/api/act", {"structure": base} | body)
    assert status == 400, data
    assert words in data["error"] and "Traceback" not in data["error"]


def test_bad_requests_are_json_errors(server: PlaygroundServer, monkeypatch: pytest.MonkeyPatch) -> None:
    assert call(server, "GET", "/api/nothing")[0] == 404
    status, data = call(server, "GET", "/api/act")
    assert status == 405 and "use POST" in data["error"]
    assert call(server, "POST", "/api/act", raw=b"{not json")[1]["error"].startswith("the request body is not valid JSON")
    assert call(server, "POST", "/api/act", raw=b"[1, 2]")[1]["error"] == "the request body must be a JSON object"
    assert call(server, "POST", "/api/act", raw="\u00e9".encode("latin-1"))[0] == 400
    host, port = server.server_address[:2]
    # not application/json (what a form of another web site would send): refused
    conn = http.client.HTTPConnection(str(host), port, timeout=30)
    conn.request("POST", "/api/act", body=b"{}", headers={"Content-Type": "text/plain"})
    r = conn.getresponse()
    assert r.status == 415 and "application/json" in json.loads(r.read())["error"]
    # another Host (a DNS-rebinding page): refused
    conn = http.client.HTTPConnection(str(host), port, timeout=30)
    conn.request("GET", "/api/info", headers={"Host": "evil.example:80"})
    assert conn.getresponse().status == 403
    # a body announced too large: refused before it is read
    conn = http.client.HTTPConnection(str(host), port, timeout=30)
    conn.putrequest("POST", "/api/act")
    conn.putheader("Content-Type", "application/json")
    conn.putheader("Content-Length", str(64 * 1024 * 1024))
    conn.endheaders()
    r = conn.getresponse()
    assert r.status == 413 and "larger than" in json.loads(r.read())["error"]
    # a request line that is not HTTP: the base class's error, as JSON
    with socket.create_connection((str(host), port), timeout=30) as sock:
        sock.sendall(b"NONSENSE\r\n\r\n")
        reply = sock.recv(65536).decode()
    assert '{"error":"Bad request syntax' in reply and "Traceback" not in reply
    # an unexpected exception: a 500 with a JSON message, never a traceback page
    def boom(body: Any) -> Any:
        raise RuntimeError("surprise")

    monkeypatch.setattr(api, "act", boom)
    status, data = call(server, "POST", "/api/act", {"structure": {}})
    assert status == 500 and data["error"] == "internal error: RuntimeError: surprise"


# ---------------------------------------------------------------------------------------- pictures


def test_the_scene_is_the_pictures_scene(server: PlaygroundServer) -> None:
    """Colours, arrows and failure markers are those :mod:`drystone.render` computes for the picture."""
    from matplotlib.colors import to_hex

    from drystone.render import RenderOptions, failure_markers, load_norm, scene_of
    from drystone.render.style import DEFAULT_STYLE

    frames = arch_frames(server)
    held = frames[2]
    s = api.structure_of(held["structure"])
    scene = scene_of(s)
    norm = load_norm([scene], RenderOptions(forces=True))
    fills = [to_hex(c) for c in DEFAULT_STYLE.load_colours(norm.values(scene))]
    got = held["scene"]
    assert [e["fill"] for e in got["elements"] if not e["ground"]] == fills
    assert got["colorbar"]["label"] == norm.label
    lengths = [np.hypot(*a["vec"]) for a in got["arrows"]]
    assert max(lengths) == pytest.approx(1.0, abs=1e-3)  # the largest force is one side length
    assert {a["kind"] for a in got["arrows"]} >= {"weight", "robot"}
    assert {a["kind"] for a in frames[3]["scene"]["arrows"]} >= {"normal", "friction", "weight"}
    fell = api.act({"structure": held["structure"], "step": 3, "action": {"robot": 0, "place": {
        "shape": "hexagon", "cells": (np.array(api.catalogue("hexagon").cells) + [20, 8, 0]).tolist()}, "hold": False}})
    fscene = scene_of(api.structure_of(fell["frame"]["structure"]))
    assert len(fell["frame"]["scene"]["failures"]) == len(failure_markers(fscene)) > 0


# ---------------------------------------------------------------------------------------- the mask


def test_the_mask_is_the_environments_mask(server: PlaygroundServer) -> None:
    import gymnasium as gym

    import drystone.envs  # noqa: F401 - registers the ids

    d = new(server)
    frames = arch_frames(server)
    env = gym.make("drystone/Exp53-v0").unwrapped
    env.reset(options={"gap": 3})
    for n in range(3):
        f = frames[n]
        m = ok(server, "POST", "/api/mask", {"structure": f["structure"], "context": d["context"],
                                              "status": f["outcome"]})
        assert m["robot"] == n % 2 and m["n"] == env.action_set.n
        assert [a["index"] for a in m["actions"]] == np.flatnonzero(env.action_masks()).tolist()
        assert m["legal"] == len(m["actions"]) > 0
        assert all(a["cells"] and isinstance(a["fits"], bool) for a in m["actions"])
        # step the environment with the arch's action (the playground's frame n+1)
        nxt = frames[n + 1]["action"]["place"]["cells"]
        index = next(x["index"] for x in m["actions"] if sorted(x["cells"]) == sorted(nxt))
        env.step(index)
    ended = ok(server, "POST", "/api/mask", {"structure": frames[3]["structure"], "context": d["context"],
                                             "status": "success"})
    assert ended["legal"] == 0 and "all zero" in ended["note"]
    status, data = call(server, "POST", "/api/mask", {"structure": frames[0]["structure"], "robot": 3})
    assert status == 400 and "robot index below 2" in data["error"]
    status, data = call(server, "POST", "/api/mask", {"structure": frames[0]["structure"], "context": {"mode": "x"}})
    assert status == 400 and "context.mode" in data["error"]


# ---------------------------------------------------------------------------------------- files


def test_files_open_and_save(server: PlaygroundServer, folder: Path) -> None:
    files = ok(server, "GET", "/api/files")["files"]
    assert files == ["arch.json", "episodes/arch-gap3.json"]  # hidden folders and other files are left out
    d = ok(server, "GET", "/api/open?path=arch.json")
    assert d["kind"] == "structure" and d["path"] == "arch.json" and len(d["frames"]) == 1
    assert d["frames"][0]["verdict"] == check_json(folder / "arch.json")
    assert d["context"]["setup"] is None and d["context"]["blocks"][:4] == list(api.FILE_BLOCKS)
    ep = ok(server, "POST", "/api/open", {"path": "episodes/arch-gap3.json"})
    assert ep["kind"] == "episode" and ep["outcome"] == "success" and len(ep["frames"]) == 4
    text = (folder / "episodes" / "arch-gap3.json").read_text()
    assert ok(server, "POST", "/api/open", {"text": text, "name": "mine.json"})["frames"] == ep["frames"]
    status, data = call(server, "POST", "/api/open", {"text": "{oops", "name": "mine.json"})
    assert status == 400 and data["error"].startswith("mine.json: not valid JSON")
    status, data = call(server, "POST", "/api/open", {"text": json.dumps({"format": "x"})})
    assert status == 400 and "not a drystone file" in data["error"]
    assert call(server, "POST", "/api/open", {})[0] == 400
    assert call(server, "GET", "/api/open?path=missing.json")[0] == 404

    frames = arch_frames(server)
    doc = frames[2]["structure"]
    saved = ok(server, "POST", "/api/save", {"path": "out/held.json", "kind": "structure", "document": doc})
    assert saved["path"] == "out/held.json" and saved["verdict"] == frames[2]["verdict"]
    assert check_json(folder / "out" / "held.json") == frames[2]["verdict"]
    status, data = call(server, "POST", "/api/save", {"path": "out/held.json", "kind": "structure", "document": doc})
    assert status == 409 and "overwrite" in data["error"]
    assert ok(server, "POST", "/api/save", {"path": "out/held.json", "kind": "structure", "document": doc,
                                            "overwrite": True})["bytes"] > 0
    episode = {"format": "drystone.episode/1",
               "setup": {k: frames[0]["structure"][k] for k in ("grid", "physics", "grounds")},
               "actions": [f["action"] for f in frames[1:]]}
    r = ok(server, "POST", "/api/save", {"path": "out/arch.json", "kind": "episode", "document": episode})
    assert (r["outcome"], r["actions"]) == ("success", 3)
    again = ok(server, "GET", "/api/open?path=out/arch.json")
    assert again["meta"]["outcome"] == "success" and again["meta"]["source"] == "drystone playground"
    assert [f["structure"] for f in again["frames"]] == [f["structure"] for f in frames]
    status, data = call(server, "POST", "/api/save", {"path": "bad.json", "kind": "structure",
                                                      "document": {"format": "drystone.structure/1"}})
    assert status == 400 and data["error"].startswith("document: 'grid' must be")
    status, data = call(server, "POST", "/api/save", {"path": "bad.json", "kind": "picture", "document": doc})
    assert status == 400 and "'kind' must be" in data["error"]
    assert not (folder / "bad.json").exists()
    assert call(server, "POST", "/api/save", {"path": "out", "kind": "structure", "document": doc})[0] == 400


@pytest.mark.parametrize("path", [
    "../escape.json", "../../etc/passwd.json", "a/../../escape.json", "/tmp/escape.json", "..\\escape.json",
    "out/../../escape.json",
])
def test_paths_outside_the_folder_are_refused(server: PlaygroundServer, folder: Path, path: str) -> None:
    doc = new(server)["frames"][0]["structure"]
    before = sorted(p.name for p in folder.parent.iterdir())
    status, data = call(server, "POST", "/api/save", {"path": path, "kind": "structure", "document": doc})
    assert status == 403 and "outside the playground's folder" in data["error"]
    status, _ = call(server, "GET", "/api/open?path=" + urllib.request.quote(path))
    assert status == 403
    assert call(server, "POST", "/api/open", {"path": path})[0] == 403
    assert sorted(p.name for p in folder.parent.iterdir()) == before  # nothing was written next to the folder


def test_links_out_of_the_folder_and_odd_paths_are_refused(server: PlaygroundServer, folder: Path,
                                                           tmp_path: Path) -> None:
    outside = tmp_path / "outside.json"
    outside.write_text((folder / "arch.json").read_text())
    (folder / "link.json").symlink_to(outside)
    (folder / "linkdir").symlink_to(tmp_path, target_is_directory=True)
    try:
        status, data = call(server, "GET", "/api/open?path=link.json")
        assert status == 403 and "through a link" in data["error"]
        doc = new(server)["frames"][0]["structure"]
        status, _ = call(server, "POST", "/api/save", {"path": "linkdir/new.json", "kind": "structure", "document": doc})
        assert status == 403 and not (tmp_path / "new.json").exists()
        for bad, code in (("notes.txt", 400), ("", 400), ("a\u0000b.json", 400), ("x" * 2000 + ".json", 400)):
            assert call(server, "POST", "/api/open", {"path": bad})[0] == code, bad
    finally:
        (folder / "link.json").unlink()
        (folder / "linkdir").unlink()


# ---------------------------------------------------------------------------------------- plans


def wait_job(server: PlaygroundServer, job: str, timeout: float = 120) -> dict[str, Any]:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        j = ok(server, "GET", f"/api/plan/{job}")
        if j["status"] != "running":
            return j  # type: ignore[no-any-return]
        time.sleep(0.2)
    raise AssertionError(f"plan {job} still running after {timeout} s")


def test_finish_this_bridge_plans_from_the_current_state(server: PlaygroundServer) -> None:
    d = new(server, "exp5.3", 3)
    f1 = arch_frames(server)[1]  # one block placed: the planner finishes from there
    job = ok(server, "POST", "/api/plan", {"structure": f1["structure"], "context": d["context"], "step": 2,
                                           "budget": 30})
    assert job["status"] == "running" and len(job["job"]) == 16
    done = wait_job(server, job["job"])
    assert done["status"] == "done" and done["found"], done
    assert done["frames"][-1]["outcome"] == "success"
    assert [f["index"] for f in done["frames"]] == list(range(2, 2 + len(done["frames"])))
    assert done["actions"] == [f["action"] for f in done["frames"]]
    assert done["actions"][0]["robot"] == 1  # robot 1's turn after robot 0 placed
    # the whole episode, the playground's action and the plan's, replays to a success
    spec = parse_episode({"format": "drystone.episode/1",
                          "setup": {k: d["frames"][0]["structure"][k] for k in ("grid", "physics", "grounds")},
                          "actions": [f1["action"], *done["actions"]]})
    assert replay(spec).success


def test_a_slow_plan_blocks_nothing_and_is_cancelled(server: PlaygroundServer) -> None:
    d = new(server, "exp5.3", 19)
    f0 = d["frames"][0]
    body = {"structure": f0["structure"], "context": d["context"], "step": 1, "budget": 100}
    job = ok(server, "POST", "/api/plan", body)
    try:
        time.sleep(2.0)  # the child has started and is searching (its budget is 100 s)
        assert ok(server, "GET", f"/api/plan/{job['job']}")["status"] == "running"
        t0 = time.perf_counter()
        frames = arch_frames(server)  # four requests while the search runs in its own process
        assert time.perf_counter() - t0 < 10 and frames[-1]["outcome"] == "success"
        server.jobs.max_running = 1
        status, data = call(server, "POST", "/api/plan", body)
        assert status == 429 and "running" in data["error"]
    finally:
        server.jobs.max_running = 2
        cancelled = ok(server, "POST", f"/api/plan/{job['job']}/cancel", {})
    assert cancelled["status"] == "cancelled"
    proc = server.jobs.get(job["job"]).process
    assert proc is not None and proc.poll() is not None  # the search's process was ended
    assert ok(server, "GET", f"/api/plan/{job['job']}")["status"] == "cancelled"
    assert ok(server, "DELETE", f"/api/plan/{job['job']}")["status"] == "cancelled"  # idempotent


@pytest.mark.parametrize(("body", "status", "words"), [
    ({"budget": 0}, 400, "'budget' must be a number of seconds in (0, 120]"),
    ({"budget": 500}, 400, "'budget'"),
    ({"budget": "10"}, 400, "'budget'"),
    ({"seed": 1.5}, 400, "'seed' must be an integer"),
    ({"algorithm": "magic"}, 400, "unknown search"),
    ({"robot": 2}, 400, "robot index below 2"),
    ({"status": "success"}, 409, "ended in success"),
    ({"context": {"blocks": ["cube"]}}, 400, "context.blocks"),
])
def test_plan_with_bad_inputs(server: PlaygroundServer, body: dict[str, Any], status: int, words: str) -> None:
    f0 = new(server)["frames"][0]
    got, data = call(server, "POST", "/api/plan", {"structure": f0["structure"], "step": 1} | body)
    assert got == status and words in data["error"], data


def test_unknown_plan_jobs(server: PlaygroundServer) -> None:
    assert call(server, "GET", "/api/plan/0123456789abcdef")[0] == 404
    assert call(server, "POST", "/api/plan/0123456789abcdef/cancel", {})[0] == 404
    assert call(server, "GET", "/api/plan/x/y/z")[0] == 404


# ---------------------------------------------------------------------------------------- the command


def test_the_command_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as ex:
        main(["playground", "--help"])
    assert ex.value.code == 0 and "loopback" in capsys.readouterr().out
    assert main(["playground", "--setup", "exp9"]) == 2
    assert "unknown setup" in capsys.readouterr().err
    assert main(["playground", str(tmp_path / "missing.json")]) == 2
    assert "no such file" in capsys.readouterr().err
    (tmp_path / "a").mkdir()
    (tmp_path / "b.json").write_text("{}")
    assert main(["playground", str(tmp_path / "b.json"), "--dir", str(tmp_path / "a")]) == 2
    assert "outside the folder" in capsys.readouterr().err
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        assert main(["playground", "--port", str(busy.getsockname()[1])]) == 2
    assert "cannot listen" in capsys.readouterr().err


def test_the_command_serves_until_stopped(tmp_path: Path) -> None:
    shutil.copy(ROOT / "examples" / "arch-links-gap3.json", tmp_path / "arch.json")
    proc = subprocess.Popen([sys.executable, "-m", "drystone", "playground", str(tmp_path / "arch.json"),
                             "--port", "0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        assert line.startswith("drystone playground: http://127.0.0.1:"), line
        url = line.split()[2]
        with urllib.request.urlopen(url + "api/info", timeout=30) as r:
            info = json.loads(r.read())
        assert info["start"] == {"path": "arch.json"} and info["root"] == str(tmp_path.resolve())
    finally:
        proc.terminate()
        proc.wait(30)


def test_the_api_is_documented() -> None:
    doc = (ROOT / "docs" / "playground.md").read_text()
    from drystone.commands.playground_server import ROUTES

    for route, methods in ROUTES.items():
        for method in methods:
            shown = "/api/" + route.replace("ID", "{job}")
            assert f"{method} {shown}" in doc, f"docs/playground.md does not document {method} {shown}"


# ---------------------------------------------------------------------------------------- the browser


def wait_until(page: Any, expression: str, timeout: float = 30) -> None:
    """Poll a JavaScript expression until it is true (``wait_for_function`` evaluates a string, which the
    page's Content-Security-Policy forbids)."""
    end = time.monotonic() + timeout
    while not page.evaluate(expression):
        if time.monotonic() > end:
            raise AssertionError(f"still false after {timeout} s: {expression}")
        time.sleep(0.05)


def _chromium() -> str:
    path = os.environ.get("DRYSTONE_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
    if not path:
        pytest.skip("Debian's chromium is not installed (apt-get install chromium; `make test` installs it where "
                    "apt-get is available); the playground's browser test needs a headless Chromium")
    return path


def test_the_page_builds_an_arch_by_clicking(server: PlaygroundServer, folder: Path) -> None:
    """Three blocks placed by clicking sides on the page; the verdict shown is ``drystone check``'s."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("playwright is not installed (pip install playwright; `make test` installs it)")
    chromium = _chromium()
    with sync_playwright() as p:
        try:
            browser = p.chromium.launch(executable_path=chromium, headless=True, args=["--no-sandbox"])
        except Exception as exc:  # noqa: BLE001 - a browser that cannot start is a skip, with the reason
            pytest.skip(f"{chromium} does not start under Playwright: {str(exc).splitlines()[0]}")
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.goto(server.url)
            page.wait_for_selector("body[data-ready='1']", timeout=30_000)
            assert page.inner_text("#verdict") == "stable, not connected"
            latencies = []
            for step, (shape, k, j, i) in enumerate(ARCH3, start=1):
                page.click(f"#palette button[data-shape='{shape}']")
                frame = page.evaluate("window.drystonePlayground.frame()")
                support = 1 if step == 1 else len(frame["scene"]["elements"]) - 1
                e = frame["scene"]["elements"][support]
                side = next(n for n, sd in enumerate(e["sides"]) if sd[4] == (k + 3) % 6 and sd[5] == j)
                ax, ay, bx, by = e["ends"][4 * side: 4 * side + 4]
                # just outside the side's middle, towards the free cell beyond it
                beyond = lattice.cell_centroids(lattice.side_neighbour(np.array(e["sides"][side][:4]))[:, :3])[0]
                mx, my = (ax + bx) / 2, (ay + by) / 2
                px, py = mx + 0.25 * (beyond[0] - mx), my + 0.25 * (beyond[1] - my)
                cx, cy = page.evaluate(f"window.drystonePlayground.clientPoint({px}, {py})")
                page.mouse.move(cx, cy)
                for _ in range(8):  # cycle the fits until the new block's side is i
                    if page.get_attribute("#hover-info", "data-new-side") == str(i):
                        break
                    page.keyboard.press("]")
                assert page.get_attribute("#hover-info", "data-new-side") == str(i), page.inner_text("#hover-info")
                page.mouse.click(cx, cy)
                wait_until(page, f"window.drystonePlayground.history() === {step + 1} && "
                                 "document.getElementById('status').dataset.busy === '0' && "
                                 "document.getElementById('status').dataset.latency !== undefined")
                latencies.append(int(page.get_attribute("#status", "data-latency") or -1))
                page.evaluate("document.getElementById('status').removeAttribute('data-latency')")
            shown = page.inner_text("#verdict")
            assert shown == "stable, connected"
            assert page.get_attribute("#caption", "data-outcome") == "success"
            page.fill("#path", "clicked/arch.json")
            page.click("#save-structure")
            page.wait_for_selector("#status[data-saved='clicked/arch.json']", timeout=30_000)
            checked = check_json(folder / "clicked" / "arch.json")
            assert shown == f"{'stable' if checked['stable'] else 'UNSTABLE'}, " \
                            f"{'connected' if checked['connected'] else 'not connected'}"
            assert page.get_attribute("#verdict", "data-stable") == json.dumps(checked["stable"])
            assert page.get_attribute("#verdict", "data-connected") == json.dumps(checked["connected"])
            # undo walks back to the held state: robot forces on screen are the file's
            page.click("#undo")
            assert page.inner_text("#robot-forces").count("robot") == 2
            assert not errors, errors
            print(f"click to verdict on screen: {latencies} ms")
        finally:
            browser.close()
