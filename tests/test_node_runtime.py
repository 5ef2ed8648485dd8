"""run_node, the one start-up path: a user's mistake is one line and exit 2, a bug is a traceback.

Each case runs a node process whose ``configure``/``start`` do one thing
(raise, or finish by themselves), so the test sees what a user would: the
exit code and stderr.
"""

from __future__ import annotations

import subprocess
import sys

import pytest
from support.processes import ros_env

NODE = r'''
import sys
from concurrent.futures import Future

from netuav_common.errors import ConfigError
from netuav_common.param_specs import ParamSpec
from netuav_common.ros.lifecycle import run_node

case = sys.argv[1]


def configure(params):
    if case == "config_error":
        raise ConfigError(f"gain must be > 0, got {params['gain']}")
    if case == "key_error":
        return {}["gain"]  # a bug in a configuration builder
    return params


def start(node, config):
    if case == "start_type_error":
        raise TypeError("start() took the wrong argument")  # a bug in a node's start
    done = Future()
    done.set_result(3)
    return done


sys.exit(run_node("fake", sys.argv[:1] + sys.argv[2:], configure, start, lambda done: "done",
                  (ParamSpec("gain", 1.0, "a gain", 0.0),), finished=lambda done: done))
'''


def _run(case: str, *ros_args: str, domain: int) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", NODE, case, *ros_args], env=ros_env(domain), capture_output=True,
                          text=True, timeout=60)


@pytest.mark.parametrize(("case", "ros_args", "named"), [
    ("config_error", ("--ros-args", "-p", "gain:=0.0"), "gain must be > 0, got 0.0"),
    ("ok", ("--ros-args", "-p", "gian:=2.0"), "unknown parameter(s) gian"),
    ("ok", ("--ros-args", "-p", "gain:=-1.0"), "gain"),  # outside the declared range
    ("ok", ("--ros-args", "-p", "gain:=fast"), "gain must be a double"),
])
def test_a_configuration_error_is_one_line_and_exit_2(case, ros_args, named, ros_domain):
    res = _run(case, *ros_args, domain=ros_domain)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1, res.stderr
    assert lines[0].startswith("fake: invalid configuration: ") and named in lines[0], res.stderr


def test_an_empty_array_in_a_params_file_is_a_configuration_error(ros_domain, tmp_path):
    """rcl reads ``[]`` as "not set", which rclpy cannot declare: still the user's mistake, in one line."""
    params = tmp_path / "params.yaml"
    params.write_text("/**:\n  ros__parameters:\n    gain: []\n")
    res = _run("ok", "--ros-args", "--params-file", str(params), domain=ros_domain)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and "empty array" in lines[0], res.stderr


@pytest.mark.parametrize(("case", "error"), [("key_error", "KeyError: 'gain'"),
                                             ("start_type_error", "TypeError: start() took the wrong argument")])
def test_a_programming_error_surfaces_as_a_bug(case, error, ros_domain):
    """A KeyError in configure or a TypeError in start is not reported as the user's mistake."""
    res = _run(case, domain=ros_domain)
    assert res.returncode not in (0, 2), res.stderr
    assert "Traceback" in res.stderr and error in res.stderr and "invalid configuration" not in res.stderr, res.stderr


def test_a_node_that_finishes_exits_with_its_code_after_the_stop_order(ros_domain):
    res = _run("ok", domain=ros_domain)
    assert res.returncode == 3, res.stderr
    assert "[fake] stopping: done" in res.stderr
