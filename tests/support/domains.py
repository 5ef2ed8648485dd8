"""A ROS_DOMAIN_ID of its own for every test, across parallel runs.

Domains are claimed with an exclusive lock on a file per id, so two test
runs on one machine (or two tests in one run) never share a DDS domain.
"""

from __future__ import annotations

import fcntl
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

_LOCK_DIR = Path(os.environ.get("NETUAV_DOMAIN_LOCK_DIR", "/tmp/netuav-domain-locks"))
# Fast DDS maps a domain to UDP ports 7400 + 250 * id; ids above 232 overflow.
_FIRST, _LAST = 120, 230


@contextmanager
def claim_domain(first: int = _FIRST, last: int = _LAST) -> Iterator[int]:
    """Yield a domain id in first..last that no other live holder uses; released on exit."""
    _LOCK_DIR.mkdir(parents=True, exist_ok=True)
    span = last - first + 1
    start = os.getpid() % span
    for offset in range(span):
        domain = first + (start + offset) % span
        handle = open(_LOCK_DIR / f"{domain}.lock", "w")  # noqa: SIM115 - held while the domain is used
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        try:
            yield domain
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)
            handle.close()
        return
    raise RuntimeError(f"no free ROS domain id in {first}..{last}")
