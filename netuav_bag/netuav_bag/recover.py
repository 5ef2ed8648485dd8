"""``recover_bag BAG [--chunk-size N] [--compression C]``: repair a killed recorder's bag.

ROS-free.  Rewrites every .mcap of BAG as a complete indexed file from its
complete records (see ``netuav_bag.rosbag2.recover_bag``), rewrites metadata.yaml
and prints the recovered message count per topic and what it dropped.  Exit code 0
on success, 2 for bad arguments or a bag with nothing to recover (one line
naming the file: :mod:`netuav_common.errors`), 1 when a file cannot be written.
"""

from __future__ import annotations

import argparse
import sys

from netuav_bag.rosbag2 import DEFAULT_CHUNK_SIZE, recover_bag
from netuav_common.errors import NetuavError
from netuav_common.errors import report as report_error


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected an integer > 0, got {text!r}")
    return value


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="recover_bag", description=__doc__.split("\n\n")[1])
    parser.add_argument("bag", help="bag directory (the recorder's output)")
    parser.add_argument("--chunk-size", type=_positive, default=DEFAULT_CHUNK_SIZE,
                        help="chunk size of the rewritten file (bytes)")
    parser.add_argument("--compression", default="zstd", choices=["zstd", "lz4", "none"])
    opts = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        report = recover_bag(opts.bag, chunk_size=opts.chunk_size, compression=opts.compression)
    except NetuavError as exc:
        return report_error("recover_bag", exc)
    except OSError as exc:  # writing the repaired file (disk full, permissions)
        print(f"recover_bag: error: {exc.filename or opts.bag}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    print(report)
    print(f"metadata: {report.metadata_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
