"""scripts/evaluate.sh BAG --table DIR on a real recorded run: one CSV per message type, one row per message."""

from __future__ import annotations

import csv
import json
import math
from collections import Counter

from support.processes import REPO, run_script

EVALUATE = REPO / "scripts" / "evaluate.sh"


def test_tables_hold_every_message(recorded_graph_run, tmp_path):
    """Counted and decoded again with mcap + mcap_ros2 directly (not the reader the tables use)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    bag = recorded_graph_run.out / "bag"
    proc = run_script([str(EVALUATE), str(bag), "--table", str(tmp_path / "tables")], env=None, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    per_type: Counter[str] = Counter()
    first_state = None
    with open(bag / "bag_0.mcap", "rb") as handle:
        for schema, channel, message, decoded in make_reader(
                handle, decoder_factories=[DecoderFactory()]).iter_decoded_messages(log_time_order=True):
            per_type[schema.name] += 1
            if first_state is None and channel.topic == "/ground/uav1/state":
                first_state = (message.log_time, decoded)
    files = {p.name: p for p in (tmp_path / "tables").glob("*.csv")}
    assert set(files) == {name.replace("/", "__") + ".csv" for name in per_type}
    tables = {}
    for type_name, count in per_type.items():
        with open(files[type_name.replace("/", "__") + ".csv"], newline="") as handle:
            tables[type_name] = list(csv.DictReader(handle))
        assert len(tables[type_name]) == count, type_name
    states = [r for r in tables["netuav_msgs/msg/UavState"] if r["topic"] == "/ground/uav1/state"]
    log_ns, msg = first_state
    row = states[0]
    assert math.isclose(float(row["log_time_s"]), log_ns * 1e-9, abs_tol=1e-6)
    assert math.isclose(float(row["header.stamp"]), msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9,
                        abs_tol=1e-9)
    assert float(row["position.x"]) == msg.position.x and float(row["velocity.y"]) == msg.velocity.y
    assert json.loads(row["applied_input"]) == list(msg.applied_input)
    diag = tables["netuav_msgs/msg/GroundDiagnostics"][-1]
    assert len(json.loads(diag["estimate_x"])) == 2 and diag["compensation_mode"] == "online"
    assert int(diag["estimator_fallbacks"]) == 0
    times = [float(r["log_time_s"]) for r in states]
    assert times == sorted(times)
