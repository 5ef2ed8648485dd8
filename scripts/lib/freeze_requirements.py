"""Print pins for every distribution pip installed into this environment.

``pip freeze`` also lists the egg-info metadata that the ROS wheels carry
inside them (``rclpy``, ``action_msgs``, ...); pinning those names would ask
PyPI for unrelated packages, so only real ``.dist-info`` installs count.
"""

from __future__ import annotations

import importlib.metadata as md
import sys


def main() -> int:
    pins = {}
    for dist in md.distributions():
        path = getattr(dist, "_path", None)
        if path is None or not str(path).endswith(".dist-info"):
            continue
        if (dist.read_text("INSTALLER") or "").strip() != "pip":
            continue
        name = dist.metadata["Name"]
        if name.lower() in {"pip"}:
            continue
        pins[name.lower()] = f"{name}=={dist.version}"
    sys.stdout.write("\n".join(pins[k] for k in sorted(pins)) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
