"""Hostile configuration files (issue 30): scenarios, delay traces, checkpoints under the error contract.

A bad file raises the reader's :class:`NetuavError` (one line naming the
file, exit code 2), never another exception; random valid files load to what
was generated; random mutations either load or are refused that way. A few
cases run the command-line tools to check the one line and the exit code.
Study files are netuav_paper's (its test_hostile_studies.py).
"""

from __future__ import annotations

import math
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from netuav_common.errors import CheckpointError, ConfigError, NetuavError, TraceError
from netuav_ground.checkpoint import restore_checkpoint
from netuav_netem.trace_delay import TraceDelay
from netuav_sim.scenario import Scenario

PROPERTY = settings(max_examples=200, derandomize=True, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])
BOMB = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n"
    for p, c in zip("abcdefg", "bcdefgh"))


def _lying_npz(path: Path) -> None:
    """An .npz whose array header claims 10^12 float64s in a member of a few bytes."""
    np.savez(path, **{"uav1/w": np.zeros(3)})
    import zipfile

    with zipfile.ZipFile(path) as zf:
        member = zf.read("uav1/w.npy")
    header = member.replace(b"'shape': (3,)", b"'shape': (1000000000000,)")
    assert header != member
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("uav1/w.npy", header)


#: kind -> (file name, writer of the damaged file, reader, expected error type, text the line must hold)
CORPUS: dict[str, tuple[str, Callable[[Path], object], Callable[[Path], object], type[NetuavError], str]] = {
    "scenario_missing": ("s.yaml", lambda p: None, Scenario.from_file, ConfigError, "scenario file not found"),
    "scenario_not_yaml": ("s.yaml", lambda p: p.write_text("/**: {ros__parameters: [1\n"), Scenario.from_file,
                          ConfigError, "line 2"),
    "scenario_binary": ("s.yaml", lambda p: p.write_bytes(bytes(range(256))), Scenario.from_file, ConfigError,
                        "not UTF-8"),
    "scenario_top_level_list": ("s.yaml", lambda p: p.write_text("- 1\n"), Scenario.from_file, ConfigError,
                                "top level"),
    "scenario_unknown_section": ("s.yaml", lambda p: p.write_text("/x: {ros__parameters: {}}\n"),
                                 Scenario.from_file, ConfigError, "key /x"),
    "scenario_parameters_not_mapping": ("s.yaml", lambda p: p.write_text("/**: {ros__parameters: 3}\n"),
                                        Scenario.from_file, ConfigError, "key /**.ros__parameters"),
    "scenario_alias_bomb": ("s.yaml", lambda p: p.write_text(BOMB), Scenario.from_file, ConfigError, "aliases"),
    "scenario_oversized": ("s.yaml", lambda p: p.write_bytes(b"") or __import__("os").truncate(p, 17 << 20),
                           Scenario.from_file, ConfigError, "at most"),
    "trace_bad_header": ("t.csv", lambda p: p.write_text("delay\n0.1\n"), TraceDelay.from_csv, TraceError,
                         "line 1"),
    "trace_not_number": ("t.csv", lambda p: p.write_text("delay_s\n0.1\nabc\n"), TraceDelay.from_csv, TraceError,
                         "line 3"),
    "trace_overlong_line": ("t.csv", lambda p: p.write_text("delay_s\n" + "1" * 100_000 + "\n"),
                            TraceDelay.from_csv, TraceError, "line 2: line longer than"),
    "trace_binary": ("t.csv", lambda p: p.write_bytes(b"delay_s\n\xff\xfe\x00\n"), TraceDelay.from_csv,
                     TraceError, "not UTF-8"),
    "trace_time_backwards": ("t.csv", lambda p: p.write_text("time_s,delay_s\n1,0.1\n0.5,0.1\n"),
                             TraceDelay.from_csv, TraceError, "line 3: time_s must be strictly increasing"),
    "trace_empty": ("t.csv", lambda p: p.write_text(""), TraceDelay.from_csv, TraceError, "no header"),
    "checkpoint_garbage": ("c.npz", lambda p: p.write_bytes(b"PK\x03\x04" + bytes(100)),
                           lambda p: restore_checkpoint(p, []), CheckpointError, "cannot be restored"),
    "checkpoint_lying_array_header": ("c.npz", _lying_npz, lambda p: restore_checkpoint(p, []), CheckpointError,
                                      "member uav1/w.npy"),
}


def test_corpus_size() -> None:
    assert len(CORPUS) >= 15


@pytest.mark.parametrize("kind", sorted(CORPUS))
def test_damaged_configuration_is_one_line(kind: str, tmp_path: Path) -> None:
    name, damage, read, error, text = CORPUS[kind]
    path = tmp_path / name
    damage(path)
    with pytest.raises(error) as err:
        read(path)
    line = str(err.value)
    assert "\n" not in line and str(path) in line and text in line, line
    assert err.value.exit_code == 2


@pytest.mark.parametrize(("tool", "content", "text"), [
    ("netuav_sim.scenario_check", "/x: {ros__parameters: {}}\n", "bad.yaml: key /x: unknown section"),
])
def test_cli_prints_one_line_and_exits_2(tool: str, content: str, text: str, tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(content)
    proc = subprocess.run([sys.executable, "-m", tool, str(path)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.strip().splitlines() if not ln.startswith("pybullet build time")]  # C import
    assert len(lines) == 1 and text in lines[0] and "Traceback" not in proc.stderr, proc.stderr


delays = st.lists(st.floats(0.0, 10.0, allow_nan=False), min_size=1, max_size=30)


@PROPERTY
@given(values=delays, timed=st.booleans())
def test_random_valid_traces_load(tmp_path: Path, values: list[float], timed: bool) -> None:
    path = tmp_path / "trace.csv"
    rows = [f"{i * 0.5!r},{v!r}" if timed else repr(v) for i, v in enumerate(values)]
    path.write_text(("time_s,delay_s" if timed else "delay_s") + "\n# a comment\n" + "\n".join(rows) + "\n")
    trace = TraceDelay.from_csv(path)
    assert trace.describe()["type"] == "trace"
    assert len(trace) == len(values)
    if not timed:
        rng = np.random.default_rng(0)
        assert [trace.sample(0.0, rng) for _ in values] == values


def mutate(data: st.DataObject, text: bytes) -> bytes:
    """Truncate, insert or overwrite bytes at drawn places."""
    raw = bytearray(text)
    for _ in range(data.draw(st.integers(1, 3))):
        op = data.draw(st.sampled_from(["cut", "insert", "set"]))
        at = data.draw(st.integers(0, len(raw)))
        if op == "cut":
            del raw[at:]
        elif op == "insert":
            raw[at:at] = data.draw(st.binary(min_size=1, max_size=8))
        elif at < len(raw):
            raw[at] = data.draw(st.integers(0, 255))
    return bytes(raw)


@PROPERTY
@given(data=st.data())
def test_mutated_traces_load_or_are_refused(tmp_path: Path, data: st.DataObject) -> None:
    path = tmp_path / "trace.csv"
    path.write_bytes(mutate(data, b"time_s,delay_s\n0.0,0.1\n0.5,0.25\n1.0,0.3\n"))
    try:
        trace = TraceDelay.from_csv(path)
    except TraceError as exc:
        assert "\n" not in str(exc) and str(path) in str(exc)
    else:
        assert len(trace) >= 1


names = st.text("abcdefgh_", min_size=1, max_size=6).filter(lambda s: not s.startswith("_"))
scalars = st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=False, allow_infinity=False),
                    st.booleans(), st.text("abc xyz", max_size=8))
params = st.recursive(st.dictionaries(names, scalars, min_size=1, max_size=4),
                      lambda inner: st.dictionaries(names, st.one_of(scalars, inner), min_size=1, max_size=3),
                      max_leaves=12)


def flat(tree: dict, prefix: str = "") -> dict:
    """The dotted names of a nested tree, written here independently of param_tree."""
    out: dict = {}
    for k, v in tree.items():
        out.update(flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v})
    return out


@PROPERTY
@given(shared=params, ground=params, relay=params)
def test_random_valid_scenarios_load(tmp_path: Path, shared: dict, ground: dict, relay: dict) -> None:
    path = tmp_path / "scenario.yaml"
    doc = {"/**": {"ros__parameters": shared}, "/**/ground_station": {"ros__parameters": ground},
           "/**/delay_relay": {"ros__parameters": relay}}
    path.write_text(yaml.safe_dump(doc))
    scenario = Scenario.from_file(path)
    assert (scenario.shared, scenario.ground, scenario.relay) == (flat(shared), flat(ground), flat(relay))


@PROPERTY
@given(data=st.data())
def test_mutated_scenarios_load_or_are_refused(tmp_path: Path, data: st.DataObject) -> None:
    path = tmp_path / "scenario.yaml"
    text = b"/**:\n  ros__parameters:\n    n_uav: 2\n    seed: 1\n/simulation:\n  ros__parameters:\n    duration: 5.0\n"
    path.write_bytes(mutate(data, text))
    try:
        scenario = Scenario.from_file(path)
    except ConfigError as exc:
        assert "\n" not in str(exc) and str(path) in str(exc)
    else:
        assert math.isfinite(len(scenario.shared))
