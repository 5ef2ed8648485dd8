"""Load generator and sink for the relay and recorder benchmarks (a separate process each).

    python relay_load.py pub  --n-uav N --phases RATE:SECONDS,... [--topics relay|flat:K] [--out FILE]
    python relay_load.py sub  --n-uav N --out FILE [--records]

``pub`` publishes UavState on /uav<i>/state and ControlSequence on
/ground/uav<i>/control (``--topics relay``), or UavState on /bench/t<k>
(``--topics flat:K``), round-robin over the topics at a total RATE msg/s for
SECONDS per phase (1 s pause between phases), publisher QoS reliable keep-last
``--depth`` (default 10, as the graph's publishers).  Messages are serialized once
and only their ``seq`` (phase * 1e9 + index) and ``header.stamp`` bytes are
patched, then published raw, so the generator costs a few microseconds per
message.  It waits until every publisher has matched ``--min-subs``
subscribers (+0.5 s), and at the end for every reliable ack.  Writes
``{"phases": [{"rate", "seconds", "sent", "elapsed"}]}`` to ``--out``.

``sub`` subscribes raw to the relay's outputs (/uav<i>/control,
/ground/uav<i>/state) and, with ``--records``, /netem/records; it drains each
subscription in its callback (``take_message``) and keeps, per message,
(topic index, seq, receive ns, header stamp ns).  On SIGINT/SIGTERM it
writes them (numpy .npz) to ``--out``; the records are kept raw and decoded
by the caller.
"""

from __future__ import annotations

import argparse
import json
import signal
import struct
import sys
import time

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import serialize_message

from netuav_common.ros.qos import reliable_qos
from netuav_msgs.msg import ControlSequence, DelayRecord, UavState

SINK_QOS = reliable_qos(2000)
RECORDS_QOS = reliable_qos(200)
_SENTINEL = 0x0123456789ABCDEF
PHASE_BASE = 1_000_000_000


def template(msg_type) -> tuple[bytearray, int, int]:
    """Serialized message, offset of its uint64 seq and of its header stamp."""
    msg = msg_type()
    msg.header.frame_id = "world"
    msg.seq = _SENTINEL
    msg.header.stamp.sec = 0x7A7B7C7D
    msg.uav_id = 1
    if msg_type is ControlSequence:
        msg.control_period = 0.1
        msg.inputs_x = [0.1] * 20
        msg.inputs_y = [0.2] * 20
        msg.reference_x = [2.0] * 20
        msg.reference_y = [-2.0] * 20
    data = bytearray(serialize_message(msg))
    seq_off = data.find(struct.pack("<Q", _SENTINEL))
    stamp_off = data.find(struct.pack("<i", 0x7A7B7C7D))
    assert seq_off > 0 and stamp_off > 0
    return data, seq_off, stamp_off


def relay_inputs(n: int) -> list[tuple[str, type]]:
    out = []
    for i in range(1, n + 1):
        out += [(f"/uav{i}/state", UavState), (f"/ground/uav{i}/control", ControlSequence)]
    return out


def relay_outputs(n: int) -> list[tuple[str, type]]:
    out = []
    for i in range(1, n + 1):
        out += [(f"/ground/uav{i}/state", UavState), (f"/uav{i}/control", ControlSequence)]
    return out


def topics_for(kind: str, n: int) -> list[tuple[str, type]]:
    if kind == "relay":
        return relay_inputs(n)
    k = int(kind.split(":", 1)[1])
    return [(f"/bench/t{j}", UavState) for j in range(k)]


def run_pub(args: argparse.Namespace) -> int:
    rclpy.init()
    node = rclpy.create_node("bench_load_pub")
    topics = topics_for(args.topics, args.n_uav)
    qos = reliable_qos(args.depth)
    pubs = [node.create_publisher(t, name, qos) for name, t in topics]
    templates = {t: template(t) for t in (UavState, ControlSequence)}
    bufs = [bytearray(templates[t][0]) for _, t in topics]
    offs = [templates[t][1:] for _, t in topics]
    deadline = time.monotonic() + args.wait
    while any(p.get_subscription_count() < args.min_subs for p in pubs):
        if time.monotonic() > deadline:
            print("pub: subscribers did not match", file=sys.stderr)
            return 3
        time.sleep(0.05)
    time.sleep(0.5)
    results = []
    n_top = len(pubs)
    pack_q = struct.Struct("<Q").pack_into
    pack_t = struct.Struct("<iI").pack_into
    for p_idx, phase in enumerate(args.phases.split(",")):
        rate_s, secs_s = phase.split(":")
        rate, secs = float(rate_s), float(secs_s)
        total = int(rate * secs)
        sent = 0
        base = (p_idx + 1) * PHASE_BASE
        t0 = time.monotonic()
        while sent < total:
            due = min(total, int((time.monotonic() - t0) * rate) + 1)
            while sent < due:
                j = sent % n_top
                buf = bufs[j]
                so, to = offs[j]
                pack_q(buf, so, base + sent // n_top)
                now = time.time_ns()
                pack_t(buf, to, now // 1_000_000_000, now % 1_000_000_000)
                pubs[j].publish(bytes(buf))
                sent += 1
            nxt = t0 + (sent + 1) / rate
            delay = nxt - time.monotonic()
            if delay > 0.0002:
                time.sleep(delay)
        elapsed = time.monotonic() - t0
        results.append({"rate": rate, "seconds": secs, "sent": sent, "elapsed": elapsed,
                        "per_topic": sent // n_top})
        time.sleep(args.pause)
    if hasattr(pubs[0], "wait_for_all_acked"):
        from rclpy.duration import Duration

        for p in pubs:
            p.wait_for_all_acked(Duration(seconds=2))
    with open(args.out, "w") as f:
        json.dump({"phases": results, "topics": [n for n, _ in topics]}, f)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def run_sub(args: argparse.Namespace) -> int:
    rclpy.init()
    node = rclpy.create_node("bench_load_sub")
    topics = relay_outputs(args.n_uav) if args.topics == "relay" else topics_for(args.topics, args.n_uav)
    seq_off = {UavState: template(UavState)[1], ControlSequence: template(ControlSequence)[1]}
    stamp_off = {UavState: template(UavState)[2], ControlSequence: template(ControlSequence)[2]}
    rows: list[tuple[int, int, int, int]] = []
    records: list[bytes] = []
    unpack_q = struct.Struct("<Q").unpack_from
    unpack_t = struct.Struct("<iI").unpack_from
    subs = []
    stop = {"flag": False}

    def make_cb(idx: int, msg_type, holder: list):
        so, to = seq_off[msg_type], stamp_off[msg_type]
        append = rows.append

        def cb(data: bytes) -> None:
            now = time.time_ns()
            s, ns = unpack_t(data, to)
            append((idx, unpack_q(data, so)[0], now, s * 1_000_000_000 + ns))
            sub = holder[0]
            with sub.handle:
                take = sub.handle.take_message
                while True:
                    taken = take(msg_type, True)
                    if taken is None:
                        break
                    d = taken[0]
                    now = time.time_ns()
                    s, ns = unpack_t(d, to)
                    append((idx, unpack_q(d, so)[0], now, s * 1_000_000_000 + ns))
        return cb

    for idx, (name, t) in enumerate(topics):
        holder: list = []
        sub = node.create_subscription(t, name, make_cb(idx, t, holder), SINK_QOS, raw=True)
        holder.append(sub)
        subs.append(sub)
    if args.records:
        holder_r: list = []

        def rec_cb(data: bytes) -> None:
            records.append(data)
            sub = holder_r[0]
            with sub.handle:
                while True:
                    taken = sub.handle.take_message(DelayRecord, True)
                    if taken is None:
                        break
                    records.append(taken[0])
        rsub = node.create_subscription(DelayRecord, "/netem/records", rec_cb, SINK_QOS, raw=True)
        holder_r.append(rsub)

    def on_signal(*_):
        stop["flag"] = True
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    print("sub: ready", flush=True)
    matched = False
    while not stop["flag"]:
        ex.spin_once(timeout_sec=0.1)
        if not matched and all(s.get_publisher_count() >= 1 for s in subs):
            matched = True
            print("sub: matched", flush=True)
    arr = np.array(rows, dtype=np.int64).reshape(-1, 4)
    np.savez(args.out, rows=arr, topics=np.array([n for n, _ in topics]),
             records=np.array(records, dtype=object))
    print(f"sub: {len(rows)} messages, {len(records)} records", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("role", choices=("pub", "sub"))
    ap.add_argument("--n-uav", type=int, default=10)
    ap.add_argument("--phases", default="200:5")
    ap.add_argument("--topics", default="relay")
    ap.add_argument("--out", required=True)
    ap.add_argument("--records", action="store_true")
    ap.add_argument("--min-subs", type=int, default=1)
    ap.add_argument("--wait", type=float, default=30.0)
    ap.add_argument("--pause", type=float, default=1.0)
    ap.add_argument("--depth", type=int, default=10, help="publisher keep-last depth (default 10, as the graph)")
    args = ap.parse_args()
    return run_pub(args) if args.role == "pub" else run_sub(args)


if __name__ == "__main__":
    sys.exit(main())
