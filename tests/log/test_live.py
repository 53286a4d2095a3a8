"""`emds-lab log.live=true` serves the run on the Foxglove SDK's WebSocket server.

A loopback client speaks the Foxglove WebSocket protocol (subprotocol
``foxglove.sdk.v1``) to a real short trial in a subprocess: it gets the server
info, the channel advertisements of the run's topics, subscribes, and gets
message frames while the trial runs (``log.live_wait_s`` holds the trial after its first
step until the client subscribes, so a loaded machine cannot make it miss the run); the trial
then ends cleanly and its ``run.mcap`` is complete.
"""

from __future__ import annotations

import asyncio
import json
import os
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

from emds_lab.log import read_run

from ..conftest import REPO

websockets = pytest.importorskip("websockets")

SUBPROTOCOL = "foxglove.sdk.v1"
EXPECTED = {"/loop/state": "emds_lab.LoopState", "/tf": "foxglove.FrameTransforms",
            "/scene": "foxglove.SceneUpdate", "/filter/particles": "foxglove.PointCloud"}
MESSAGE_DATA = 0x01  # binary opcode of a message frame


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


async def _watch(port: int, proc: subprocess.Popen, deadline: float) -> dict:
    """Connect (retrying until the server is up), subscribe to every channel, collect frames."""
    while True:
        if proc.poll() is not None or time.monotonic() > deadline:
            raise AssertionError(f"no live server on port {port} (run exit code {proc.poll()})")
        try:
            ws = await websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL],
                                          open_timeout=5)
            break
        except OSError:
            await asyncio.sleep(0.05)
    seen: dict = {"ops": [], "channels": {}, "messages": {}, "subprotocol": ws.subprotocol}
    by_subscription: dict[int, str] = {}
    async with ws:
        while time.monotonic() < deadline:
            try:
                frame = await asyncio.wait_for(ws.recv(), timeout=max(deadline - time.monotonic(),
                                                                       0.1))
            except (asyncio.TimeoutError, websockets.ConnectionClosed):
                break
            if isinstance(frame, str):
                msg = json.loads(frame)
                seen["ops"].append(msg["op"])
                channels = []
                if msg["op"] == "advertise":
                    channels = msg["channels"]
                    seen["channels"].update({ch["topic"]: ch for ch in channels})
                elif msg["op"] == "status" and msg["message"].startswith("Unknown channel ID"):
                    # the SDK can advertise a new channel a moment before it takes
                    # subscriptions to it: subscribe again
                    await asyncio.sleep(0.05)
                    wanted = int(msg["message"].rsplit(":", 1)[1])
                    channels = [ch for ch in seen["channels"].values() if ch["id"] == wanted]
                subs = []
                for ch in channels:
                    sub_id = len(by_subscription) + 1
                    by_subscription[sub_id] = ch["topic"]
                    subs.append({"id": sub_id, "channelId": ch["id"]})
                if subs:
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            elif frame[0] == MESSAGE_DATA:
                sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
                topic = by_subscription[sub_id]
                seen["messages"].setdefault(topic, []).append((log_time, bytes(frame[13:])))
            if all(seen["messages"].get(t) for t in EXPECTED):
                break
    return seen


def test_live_run_serves_channels_and_messages_then_ends_cleanly(tmp_path: Path) -> None:
    port, run_dir = _free_port(), tmp_path / "run"
    env = {**os.environ, "MPLBACKEND": "Agg", "HYDRA_FULL_ERROR": "0"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "emds_lab.cli", "task=search_grasp", "task.duration=10",
         "task.plot=false", "log.live=true", f"log.live_port={port}", "log.live_wait_s=60",
         f"hydra.run.dir={run_dir}"],
        cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        seen = asyncio.run(_watch(port, proc, time.monotonic() + 120))
        out, err = proc.communicate(timeout=180)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err[-3000:]
    assert "Callback failed" not in err, err[-3000:]  # the client was subscribed at shutdown
    assert seen["subprotocol"] == SUBPROTOCOL
    assert seen["ops"][0] == "serverInfo" and "advertise" in seen["ops"]
    for topic, schema in EXPECTED.items():
        channel = seen["channels"][topic]
        assert channel["schemaName"] == schema
        assert channel["encoding"] == ("json" if schema.startswith("emds_lab.") else "protobuf")
        assert seen["messages"].get(topic), f"no message frame on {topic}: {seen['ops']}"
    # a live JSON frame is the same message the file holds at that time
    log_time, data = seen["messages"]["/loop/state"][0]
    state = json.loads(data)
    assert abs(state["t"] - log_time / 1e9) < 1e-9 and len(state["x"]) == 3
    run_log = read_run(run_dir / "run.mcap")
    assert not run_log.salvaged
    assert (log_time / 1e9, state) in run_log.messages("/loop/state")
    assert json.loads(out.strip().splitlines()[-1])["duration"] > 0
    _check_live_layout(seen["channels"])


def _check_live_layout(channels: dict) -> None:
    """The shipped live layout shows channels the live run advertises, every panel placed."""
    layout = json.loads((REPO / "conf" / "foxglove" / "exp1_live_layout.json").read_text())
    panels = layout["configById"]
    assert set(panels["3D!live"]["topics"]) <= set(channels)
    plotted = {p["value"].partition(".")[0] for k, v in panels.items() if k.startswith("Plot!")
               for p in v["paths"]}
    assert plotted == {"/loop/state"}
    assert panels["Log!live"]["topicToRender"] == "/log"
    placed: set[str] = set()

    def walk(node: object) -> None:
        if isinstance(node, str):
            placed.add(node)
        else:
            walk(node["first"])
            walk(node["second"])

    walk(layout["layout"])
    assert placed == set(panels)


def test_live_port_out_of_range_is_a_config_error(cli, tmp_path: Path) -> None:
    proc = cli("emds_lab.cli", "task=fig1a", "log.live=true", "log.live_port=70000",
               f"hydra.run.dir={tmp_path / 'run'}")
    assert proc.returncode == 2
    assert "log.live_port" in proc.stderr and "0..65535" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_live_port_in_use_is_a_config_error(cli, tmp_path: Path) -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        proc = cli("emds_lab.cli", "task=fig1a", "log.live=true", f"log.live_port={port}",
                   f"hydra.run.dir={tmp_path / 'run'}")
    assert proc.returncode == 2
    assert f"log.live_port': cannot serve the live view on 127.0.0.1:{port}" in proc.stderr
    assert "Traceback" not in proc.stderr
