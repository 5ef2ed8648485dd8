"""The one-line reports of a refused input: a tool's error line, and a refused configuration's."""

from __future__ import annotations

import io

from netuav_common.errors import BagError, ConfigError, report, report_configuration


def test_a_refused_configuration_is_one_line_with_exit_2():
    out = io.StringIO()
    code = report_configuration("vehicle", ConfigError("control_period must be > 0, got 0.0"), stream=out)
    assert code == 2
    assert out.getvalue() == "vehicle: invalid configuration: control_period must be > 0, got 0.0\n"


def test_a_refused_configuration_names_the_node_of_a_process_hosting_several():
    out = io.StringIO()
    report_configuration("fleet", ConfigError("uav_id must be in 1..n_uav=1, got 2"), "uav2", stream=out)
    assert out.getvalue() == "fleet: invalid configuration (uav2): uav_id must be in 1..n_uav=1, got 2\n"


def test_a_refused_file_names_the_file_and_the_place():
    out = io.StringIO()
    code = report_configuration("check_scenario", ConfigError("unknown section '/x'", "s.yaml", "key /x"), stream=out)
    assert code == 2
    assert out.getvalue() == "check_scenario: invalid configuration: s.yaml: key /x: unknown section '/x'\n"


def test_a_tool_error_is_one_line_and_a_partial_read_exits_1():
    out = io.StringIO()
    assert report("recover_bag", BagError("record length\nlies", "b.mcap", "offset 8"), stream=out) == 2
    assert report("player", BagError("damaged chunk", "b.mcap", partial="played 40 messages"), stream=out) == 1
    assert out.getvalue().splitlines() == ["recover_bag: error: b.mcap: offset 8: record length lies",
                                           "player: error: b.mcap: damaged chunk (played 40 messages)"]
