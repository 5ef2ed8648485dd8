"""The Foxglove bridge beside a running graph (scripts/run_graph.sh --foxglove), seen by protocol clients.

The suite's shared 40 s run of the default scenario (``recorded_graph_run``
in tests/conftest.py) runs with the bridge; while it runs, clients written
from the protocol spec (support/foxglove_client.py, no SDK code) connect:
one subscribes to a vehicle's state and the ground station's diagnostics
and later unsubscribes from the state; one subscribes to
everything and vanishes mid-stream; one subscribes to everything and never
reads, with a tiny receive buffer (a slow client); ten subscribe at once.
What they decoded (support/foxglove_live.py) is compared with what the
recorder wrote to the bag of the same run, read with mcap and mcap_ros2 only.
"""

from __future__ import annotations

import json
import struct
import sys
from typing import Any

import pytest
from support.foxglove_client import FoxgloveClient, layout_references
from support.foxglove_live import BRIDGE_DIAG, GROUND_DIAG, STATE, LiveRun, free_port, small_buffer_socket
from support.graph_rates import MAX_GAP_S, RATE_TOPICS, flow_problems
from support.processes import REPO, ros2_run_command, ros_env, wait_until

RUN_GRAPH = REPO / "scripts" / "run_graph.sh"
LAYOUT = REPO / "netuav_bag" / "config" / "foxglove_layout.json"
PHASE_BASE = 1_000_000_000  # relay_load.py: seq = phase * PHASE_BASE + index, phases from 1


@pytest.fixture(scope="module")
def live_run(recorded_graph_run) -> LiveRun:
    """The clients' view of the shared graph run (it runs with the bridge: tests/conftest.py)."""
    live = recorded_graph_run.live
    assert live.error is None, live.error
    return live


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


def test_server_binds_loopback(live_run, recorded_graph_run):
    """Run ends cleanly and server binds loopback with the sdk subprotocol."""
    assert recorded_graph_run.returncode == 0, recorded_graph_run.stderr[-2000:]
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
    # Compared where both saw the topic: the recorder subscribes when DDS discovery tells it of the
    # publisher, at times a Fast DDS announcement period (about 3 s) after the bridge did.
    bag_states = {m.seq: (data, _state_values(m)) for _t, data, m in bag[STATE]}
    in_both = [f for f in states if main.decode(f).seq >= min(bag_states)]
    assert len(in_both) >= 60, (len(in_both), min(bag_states))
    for frame in in_both:
        decoded = main.decode(frame)
        data, values = bag_states[decoded.seq]
        assert frame.payload == data  # forwarded as serialized, not re-encoded
        assert _state_values(decoded) == values
    bag_diags = {m.step: _diag_values(m) for _t, _d, m in bag[GROUND_DIAG]}
    for frame in diags:
        decoded = main.decode(frame)
        if decoded.step >= min(bag_diags):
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
    # The main client kept receiving the state after the other one vanished, with no silence
    # (at what rate is the bench's: graph.realtime_ok.n10_bridge, bridge.max_msgs_per_s).
    after = sorted(f.received_ns for f in main.frames if f.topic == STATE and f.received_ns > live_run.vanished_ns)
    span_s = (after[-1] - after[0]) * 1e-9
    gap_s = max(b - a for a, b in zip(after, after[1:])) * 1e-9
    assert span_s > 8 and gap_s < MAX_GAP_S, (len(after), span_s, gap_s)
    # The graph itself kept publishing all along (the recorder's view).
    _schemas, bag = _bag(live_run)
    assert not flow_problems({topic: [t for t, _d, _m in bag.get(topic, [])] for topic in RATE_TOPICS},
                             min_span_s=20.0)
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
    port = free_port()
    env = ros_env(ros_domain)
    bridge = processes.start(ros2_run_command("netuav_bag", "foxglove_bridge", [
        "--ros-args", "-p", f"port:={port}", "-p", "topic_prefixes:=['/bench']", "-p", "diagnostics_period:=0.5"]),
        env, tmp_path / "bridge.log")
    log = tmp_path / "bridge.log"
    assert wait_until(lambda: log.exists() and "listening on" in log.read_text(), 60.0)
    url = f"ws://127.0.0.1:{port}"
    reader = FoxgloveClient(url).connect()
    stalled = FoxgloveClient(url).connect(small_buffer_socket(port))
    pub_out = tmp_path / "pub.json"
    pub = processes.start([sys.executable, str(REPO / "bench" / "relay_load.py"), "pub", "--topics", "flat:4",
                           "--phases", "20:2,2000:10", "--pause", "1", "--depth", "1000", "--out", str(pub_out)],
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
    assert processes.stop(bridge, timeout=15.0) == 0  # SIGINT was enough: no SIGKILL after 15 s
    assert "server stop abandoned" in log.read_text() or "SDK outbox-full reports" in log.read_text()
    stalled.vanish()
    observer.destroy_node()
