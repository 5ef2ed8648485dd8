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


class RssSampler:
    """Samples VmRSS of named node processes under ``root`` every ``period`` s in a thread: name -> [(t, KiB)].

    ``t`` is ``time.monotonic()``.  Use as a context manager around the run.
    """

    def __init__(self, root: int, names: list[str], period: float = 0.5) -> None:
        import threading

        self.root, self.names, self.period = root, names, period
        self.samples: dict[str, list[tuple[float, int]]] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        import time

        pids: dict[str, int] = {}
        while not self._stop.is_set():
            for name in self.names:
                if name not in pids and (pid := node_pid(self.root, name)) is not None:
                    pids[name] = pid
                value = rss_kib(pids[name]) if name in pids else None
                if value is not None:
                    self.samples.setdefault(name, []).append((time.monotonic(), value))
            self._stop.wait(self.period)

    def growth_mib(self, name: str, start: float, end: float) -> tuple[float, float, float]:
        """(RSS before ``start``, the most during [start, end], their difference), MiB."""
        samples = self.samples.get(name, [])
        before = [kib for t, kib in samples if t < start]
        during = [kib for t, kib in samples if start <= t <= end]
        if not before or not during:
            raise ValueError(f"{name}: no RSS samples around the window ({len(samples)} in all)")
        return before[-1] / 1024.0, max(during) / 1024.0, (max(during) - before[-1]) / 1024.0

    def __enter__(self) -> RssSampler:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
