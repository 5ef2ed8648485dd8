"""Resident memory and process trees from /proc (Linux)."""

from __future__ import annotations

from pathlib import Path


def rss_kib(pid: int) -> int | None:
    """VmRSS of ``pid`` in KiB (None once it is gone)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except (FileNotFoundError, ProcessLookupError):
        return None
    return None


def descendants(root: int) -> dict[int, str]:
    """Every live descendant of ``root``: pid -> command line."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            text = stat.read_text()
        except OSError:
            continue
        ppid = int(text.rsplit(")", 1)[1].split()[1])
        children.setdefault(ppid, []).append(int(stat.parent.name))
    out: dict[int, str] = {}
    todo = [root]
    while todo:
        for child in children.get(todo.pop(), []):
            try:
                out[child] = Path(f"/proc/{child}/cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            todo.append(child)
    return out


def node_pid(root: int, executable: str) -> int | None:
    """The process (among ``root``'s descendants) running ``executable``: the largest one by RSS."""
    found = [(rss_kib(pid) or 0, pid) for pid, cmd in descendants(root).items()
             if f"/{executable} " in f"{cmd} " or f"/{executable}" == cmd.split(" ")[0][-len(executable) - 1:]]
    return max(found)[1] if found else None
