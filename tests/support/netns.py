"""Two hosts of a test's own: network namespaces joined by one veth pair (tests/test_netns.py has the why).

The addresses exist only inside the namespaces (host A 10.213.0.1/30, host B
10.213.0.2/30); ``lo`` is up in each. :data:`TWO_HOST_ENV` is what a DDS
process inside them needs to find the other host.
"""

from __future__ import annotations

import os
import subprocess
import time

import pytest

from .processes import wait_until

ADDR_A, ADDR_B, PREFIX = "10.213.0.1", "10.213.0.2", 30


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=20, check=check)


class TwoHosts:
    """Namespaces ``a`` and ``b`` joined by veth ``va``/``vb``; always removed by ``close``."""

    def __init__(self) -> None:
        tag = os.getpid() % 100000
        self.a, self.b = f"netuav-a-{tag}", f"netuav-b-{tag}"
        self.va, self.vb = f"nua{tag}", f"nub{tag}"
        self.made: list[str] = []

    def open(self) -> None:
        for ns in (self.a, self.b):
            res = _ip("netns", "add", ns, check=False)
            if res.returncode != 0:
                raise PermissionError(f"ip netns add {ns} failed: {res.stderr.strip()}")
            self.made.append(ns)
        # Both ends are created inside the namespaces: nothing appears on the real host.
        _ip("-n", self.a, "link", "add", self.va, "type", "veth", "peer", "name", self.vb, "netns", self.b)
        for ns, dev, addr in ((self.a, self.va, ADDR_A), (self.b, self.vb, ADDR_B)):
            _ip("-n", ns, "link", "set", "lo", "up")
            _ip("-n", ns, "addr", "add", f"{addr}/{PREFIX}", "dev", dev)
            _ip("-n", ns, "link", "set", dev, "up")
        # Let the link settle before any DDS participant starts: participants started in the
        # first second or so after the veth came up were seen never to discover the other host
        # (Fast DDS 2.14, UDPv4).  Settled = carrier on both ends and IPv6 duplicate address
        # detection finished on the link-local addresses (no "tentative"), then one second more.
        def settled() -> bool:
            for ns, dev in ((self.a, self.va), (self.b, self.vb)):
                link = _ip("-n", ns, "link", "show", dev).stdout
                addr = _ip("-n", ns, "addr", "show", dev).stdout
                if "LOWER_UP" not in link or "tentative" in addr:
                    return False
            return True

        if not wait_until(settled, 15.0, 0.2):
            raise subprocess.CalledProcessError(1, "the veth pair did not come up")
        time.sleep(1.0)

    def link(self, up: bool) -> None:
        _ip("-n", self.a, "link", "set", self.va, "up" if up else "down")

    def close(self) -> None:
        for ns in reversed(self.made):
            _ip("netns", "delete", ns, check=False)  # the veth pair goes with its namespace
        self.made.clear()


def run_in(ns: str, cmd: list[str]) -> list[str]:
    return ["ip", "netns", "exec", ns, *cmd]


def host_env(other: str) -> dict[str, str]:
    """DDS inside a namespace: SUBNET discovery, the other host as static peer, UDP only (no shared memory)."""
    return {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_STATIC_PEERS": other, "FASTDDS_BUILTIN_TRANSPORTS": "UDPv4"}


@pytest.fixture
def two_hosts():
    """Hosts ``a`` and ``b``; the test is skipped (with the reason) where namespaces cannot be made."""
    hosts = TwoHosts()
    try:
        try:
            hosts.open()
        except (PermissionError, subprocess.CalledProcessError, FileNotFoundError) as exc:
            pytest.skip(f"this machine does not allow network namespaces / veth: {exc}")
        yield hosts
    finally:
        hosts.close()
