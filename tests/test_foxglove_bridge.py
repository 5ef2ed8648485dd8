"""The Foxglove bridge beside a running graph (scripts/run_graph.sh --foxglove), seen by protocol clients.

One 30 s run of the default scenario is shared by the tests below. While it
runs, clients written from the protocol spec (support/foxglove_client.py, no
SDK code) connect: one subscribes to a vehicle's state and the ground
station's diagnostics and later unsubscribes from the state; one subscribes to
everything and vanishes mid-stream; one subscribes to everything and never
reads, with a tiny receive buffer (a slow client); ten subscribe at once.
What they decoded is compared with what the recorder wrote to the bag of the
same run, read with mcap and mcap_ros2 only.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from support.domains import claim_domain
from support.foxglove_client import FoxgloveClient, layout_references
from support.processes import REPO, ros2_run_command, ros_env, wait_until

RUN_GRAPH = REPO / "scripts" / "run_graph.sh"
LAYOUT = REPO / "netuav_bag" / "config" / "foxglove_layout.json"
STATE, GROUND_DIAG, BRIDGE_DIAG = "/uav1/state", "/ground/diagnostics", "/diagnostics"
RUN_S = 30
PHASE_BASE = 1_000_000_000  # relay_load.py: seq = phase * PHASE_BASE + index, phases from 1


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _small_buffer_socket(port: int) -> socket.socket:
    """A connected TCP socket with a 4 KiB receive buffer (a slow client's, once it stops reading)."""
    raw = socket.socket()
    raw.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    raw.connect(("127.0.0.1", port))
    return raw


def _listening_addresses(port: int) -> set[str]:
    """Local addresses of the LISTEN sockets on ``port`` (from /proc/net/tcp and tcp6)."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            addr, hex_port = local.rsplit(":", 1)
            if state == "0A" and int(hex_port, 16) == port:
                found.add(addr)
    return found


@dataclass
class LiveRun:
    out: Path
    port: int
    returncode: int = -1
    output: str = ""
    listening: set[str] = field(default_factory=set)
    main: FoxgloveClient | None = None
    unsubscribed_ns: int = 0
    vanished_ns: int = 0
    vanished_frames: int = 0
    crowd: list[FoxgloveClient] = field(default_factory=list)
    crowd_window_s: float = 0.0
    slow_subscribed: int = 0


def _choreography(run: LiveRun) -> None:
    url = f"ws://127.0.0.1:{run.port}"
    run.listening = _listening_addresses(run.port)
    main = run.main = FoxgloveClient(url).connect()
    assert main.wait_for_channels([STATE, GROUND_DIAG, BRIDGE_DIAG, "/uav2/state"], 60.0), sorted(main.channels)
    # A slow client: everything subscribed, a 4 KiB receive buffer, never read.
    slow = FoxgloveClient(url).connect(_small_buffer_socket(run.port))
    slow.wait_for_channels(list(main.channels), 10.0)
    run.slow_subscribed = len(slow.subscribe(list(slow.channels)))
    # A client that subscribes to everything and vanishes mid-stream.
    gone = FoxgloveClient(url).connect()
    gone.wait_for_channels(list(main.channels), 10.0)
    gone.subscribe(list(gone.channels))
    gone.pump(1.0)
    run.vanished_frames = len(gone.frames)
    gone.vanish()
    run.vanished_ns = time.time_ns()
    ids = main.subscribe([STATE, GROUND_DIAG, BRIDGE_DIAG])
    main.pump(6.0)
    # Ten clients at once, each on two topics, read in threads of their own.
    run.crowd = [FoxgloveClient(url).connect() for _ in range(10)]
    for c in run.crowd:
        assert c.wait_for_channels([STATE, "/ground/uav1/state"], 10.0)
        c.subscribe([STATE, "/ground/uav1/state"])
    t0 = time.monotonic()
    threads = [threading.Thread(target=c.pump, args=(5.0,)) for c in [*run.crowd, main]]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    run.crowd_window_s = time.monotonic() - t0
    main.unsubscribe([ids[STATE]])
    run.unsubscribed_ns = time.time_ns()
    main.pump(4.0)
    closers = [threading.Thread(target=c.close) for c in [*run.crowd, main]]
    for t in closers:
        t.start()
    for t in closers:
        t.join()
    # The slow client stays connected until the graph stops: the bridge must stop all the same.


@pytest.fixture(scope="module")
def live_run(tmp_path_factory) -> LiveRun:
    run = LiveRun(out=tmp_path_factory.mktemp("foxglove") / "run", port=_free_port())
    with claim_domain() as domain:
        proc = subprocess.Popen([str(RUN_GRAPH), "--duration", str(RUN_S), "--out", str(run.out),
                                 "--foxglove", str(run.port)], env=ros_env(domain), stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, start_new_session=True)
        try:
            log = run.out / "logs" / "foxglove_bridge.log"
            assert wait_until(lambda: log.exists() and "listening on" in log.read_text(), 60.0), run.out
            _choreography(run)
            run.output, _ = proc.communicate(timeout=RUN_S + 90)
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
                run.output, _ = proc.communicate(timeout=60)
        run.returncode = proc.returncode
    return run


def _bag(run: LiveRun) -> tuple[dict[str, Any], dict[str, list[tuple[int, bytes, Any]]]]:
    """Schemas and (log time, bytes, decoded) per topic, read with mcap + mcap_ros2 only."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    schemas: dict[str, Any] = {}
    messages: dict[str, list[tuple[int, bytes, Any]]] = {}
    with open(run.out / "bag" / "bag_0.mcap", "rb") as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            schemas[channel.topic] = schema
            messages.setdefault(channel.topic, []).append((message.log_time, message.data, decoded))
    return schemas, messages


def _state_values(m: Any) -> tuple:
    return (m.uav_id, m.seq, m.header.stamp.sec, m.header.stamp.nanosec, m.position.x, m.position.y, m.position.z,
            m.velocity.x, m.velocity.y, tuple(m.applied_input), m.buffer_index, m.uplink_delay, m.failsafe)


def _diag_values(m: Any) -> tuple:
    return (m.step, m.header.stamp.sec, m.header.stamp.nanosec, m.mpc_status, m.solve_time_ms,
            tuple(m.uav_ids), tuple(m.estimate_x), tuple(m.estimate_y), tuple(m.observation_age), tuple(m.active))


def test_server_binds_loopback(live_run):
    """Run ends cleanly and server binds loopback with the sdk subprotocol."""
    assert live_run.returncode == 0, live_run.output[-2000:]
    assert live_run.listening == {"0100007F"}, live_run.listening  # 127.0.0.1 only
    main = live_run.main
    assert main.subprotocol == "foxglove.sdk.v1"  # offered with foxglove.websocket.v1, as the app does
    assert main.server_info["op"] == "serverInfo"
    stopping = (live_run.out / "logs" / "foxglove_bridge.log").read_text()
    assert "[foxglove_bridge] stopping:" in stopping


def test_channels_carry_the_recorders_schemas(live_run):
    schemas, _messages = _bag(live_run)
    channels = live_run.main.channels
    assert set(schemas) - {BRIDGE_DIAG} <= set(channels), set(schemas) - set(channels)
    for topic, schema in schemas.items():
        ch = channels[topic]
        assert (ch["encoding"], ch["schemaEncoding"]) == ("cdr", "ros2msg"), ch
        assert ch["schemaName"] == schema.name
        assert ch["schema"] == schema.data.decode(), topic  # the full definition, dependencies included


def test_decoded_messages_match_the_bag(live_run):
    """Decoded state and diagnostics are what the recorder wrote."""
    _schemas, bag = _bag(live_run)
    main = live_run.main
    states = [f for f in main.frames if f.topic == STATE]
    diags = [f for f in main.frames if f.topic == GROUND_DIAG]
    assert len(states) >= 60 and len(diags) >= 60, (len(states), len(diags))
    bag_states = {m.seq: (data, _state_values(m)) for _t, data, m in bag[STATE]}
    for frame in states:
        decoded = main.decode(frame)
        data, values = bag_states[decoded.seq]
        assert frame.payload == data  # forwarded as serialized, not re-encoded
        assert _state_values(decoded) == values
    bag_diags = {m.step: _diag_values(m) for _t, _d, m in bag[GROUND_DIAG]}
    for frame in diags:
        decoded = main.decode(frame)
        assert _diag_values(decoded) == bag_diags[decoded.step]
    # Consecutive: the live client lost none of the state messages of its window.
    seqs = sorted(main.decode(f).seq for f in states)
    assert seqs == list(range(seqs[0], seqs[-1] + 1)), seqs


def test_unsubscribe_stops_that_topic_only(live_run):
    main = live_run.main
    grace_ns = 500_000_000
    late = [f for f in main.frames if f.topic == STATE and f.received_ns > live_run.unsubscribed_ns + grace_ns]
    after = [f for f in main.frames if f.topic == GROUND_DIAG and f.received_ns > live_run.unsubscribed_ns + grace_ns]
    assert not late, len(late)
    assert len(after) >= 20, len(after)


def test_ten_clients_at_once_each_get_the_stream(live_run):
    _schemas, bag = _bag(live_run)
    bag_bytes = {data for _t, data, _m in bag[STATE]}
    expected = 10.0 * live_run.crowd_window_s
    for client in live_run.crowd:
        got = [f for f in client.frames if f.topic == STATE]
        assert len(got) >= 0.8 * expected, (len(got), expected)
        assert all(f.payload in bag_bytes for f in got)
        assert len([f for f in client.frames if f.topic == "/ground/uav1/state"]) >= 0.8 * expected


def test_vanished_and_slow_clients_do_not_slow_the_graph(live_run):
    assert live_run.vanished_frames > 0 and live_run.slow_subscribed >= 20
    main = live_run.main
    # The main client kept receiving the state at 10 Hz after the other one vanished.
    after = sorted(f.received_ns for f in main.frames if f.topic == STATE and f.received_ns > live_run.vanished_ns)
    span_s = (after[-1] - after[0]) * 1e-9
    assert span_s > 8 and abs((len(after) - 1) / span_s - 10.0) < 1.0, (len(after), span_s)
    # The graph itself held 10 Hz all along (the recorder's view).
    _schemas, bag = _bag(live_run)
    for topic in ("/uav1/state", "/uav2/state", "/ground/uav1/control"):
        times = [t for t, _d, _m in bag[topic]]
        span = (times[-1] - times[0]) * 1e-9
        assert span >= 20 and abs((len(times) - 1) / span - 10.0) < 0.5, (topic, len(times), span)
    # The bridge's diagnostics, decoded: forwarding grew, the slow client's drops were reported.
    diags = [d for d in (main.decode(f) for f in main.frames if f.topic == BRIDGE_DIAG)
             if d.status and d.status[0].name == "foxglove_bridge"]  # /diagnostics: every node's
    assert len(diags) >= 5
    values = [{kv.key: kv.value for kv in d.status[0].values} for d in diags]
    assert all(d.status[0].name == "foxglove_bridge" for d in diags)
    forwarded = [int(v["messages_forwarded"]) for v in values]
    assert forwarded == sorted(forwarded) and forwarded[-1] > forwarded[0]
    assert int(values[-1]["clients_seen"]) >= 13


def test_layout_names_only_advertised_topics_and_fields(live_run):
    channels = live_run.main.channels
    refs = layout_references(LAYOUT)
    assert len(refs) >= 20
    for ref in refs:
        topic, _, path = ref.partition(".")
        topic = topic.split("{", 1)[0]
        assert topic in channels, ref
        if path:
            field_name = path.split(".")[0].split("[")[0]
            root = channels[topic]["schema"].split("=" * 80)[0]
            fields = {line.split()[1] for line in root.splitlines()
                      if line.strip() and not line.lstrip().startswith("#") and len(line.split()) >= 2
                      and "=" not in line.split()[1]}
            assert field_name in fields, (ref, sorted(fields))


def test_stalled_client_holds_up_nothing(tmp_path, ros_domain, processes,
                                         rclpy_context):
    """2,000 msg/s through the bridge (default 1,024-message client outboxes) and a client that stops reading.

    The reading client gets every message the publisher sent (the bridge never
    waited for the stalled one); the bridge's diagnostics report the stalled
    client's full outbox at WARN level; SIGINT stops the bridge promptly with
    the stalled client still connected.  Before a client subscribes, the bridge
    has no DDS subscription on the topic.
    """
    import rclpy

    observer = rclpy.create_node("bridge_test_observer", context=rclpy_context)
    port = _free_port()
    env = ros_env(ros_domain)
    bridge = processes.start(ros2_run_command("netuav_bag", "foxglove_bridge", [
        "--ros-args", "-p", f"port:={port}", "-p", "topic_prefixes:=['/bench']", "-p", "diagnostics_period:=0.5"]),
        env, tmp_path / "bridge.log")
    log = tmp_path / "bridge.log"
    assert wait_until(lambda: log.exists() and "listening on" in log.read_text(), 60.0)
    url = f"ws://127.0.0.1:{port}"
    reader = FoxgloveClient(url).connect()
    stalled = FoxgloveClient(url).connect(_small_buffer_socket(port))
    pub_out = tmp_path / "pub.json"
    pub = processes.start([sys.executable, str(REPO / "bench" / "relay_load.py"), "pub", "--topics", "flat:4",
                           "--phases", "20:3,2000:10", "--pause", "2", "--depth", "1000", "--out", str(pub_out)],
                          env, tmp_path / "pub.log")
    topics = [f"/bench/t{k}" for k in range(4)]
    assert reader.wait_for_channels([*topics, BRIDGE_DIAG], 30.0), sorted(reader.channels)
    assert wait_until(lambda: observer.count_publishers("/bench/t0") == 1, 10.0)  # the observer's graph is current
    assert observer.count_subscribers("/bench/t0") == 0  # advertised, not subscribed on DDS
    for client in (reader, stalled):
        assert client.wait_for_channels([*topics, BRIDGE_DIAG], 30.0), sorted(client.channels)
        client.subscribe([*topics, BRIDGE_DIAG])
    assert wait_until(lambda: observer.count_subscribers("/bench/t0") == 1, 10.0)
    while pub.poll() is None:
        reader.pump(0.5)
    reader.pump(2.0)
    assert pub.returncode == 0, (tmp_path / "pub.log").read_text()[-500:]
    phases = json.loads(pub_out.read_text())["phases"]
    fast = {(f.topic, struct.unpack_from("<Q", f.payload, 28)[0]) for f in reader.frames if f.topic in topics}
    in_fast_phase = {key for key in fast if key[1] // PHASE_BASE == 2}
    assert len(in_fast_phase) == phases[1]["sent"], (len(in_fast_phase), phases[1])
    status = [s for s in (reader.decode(f).status[0] for f in reader.frames if f.topic == BRIDGE_DIAG)
              if s.name == "foxglove_bridge"]
    reports = [int({kv.key: kv.value for kv in s.values}["outbox_full_reports"]) for s in status]
    assert reports[-1] >= 1, reports
    assert any(s.level in (1, b"\x01") and "dropped" in s.message for s in status)
    reader.close()
    t0 = time.monotonic()
    assert processes.stop(bridge, timeout=15.0) == 0
    assert time.monotonic() - t0 < 10.0
    assert "server stop abandoned" in log.read_text() or "SDK outbox-full reports" in log.read_text()
    stalled.vanish()
    observer.destroy_node()
