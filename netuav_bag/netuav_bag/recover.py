"""``recover_bag BAG [--chunk-size N] [--compression C]``: repair a killed recorder's bag.

ROS-free.  Rewrites every .mcap of BAG as a complete indexed file from its
complete records (see ``netuav_bag.rosbag2.recover_bag``), rewrites metadata.yaml
and prints the recovered message count per topic.  Exit code 0 on success,
1 when the bag cannot be recovered, 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import sys

from netuav_bag.rosbag2 import DEFAULT_CHUNK_SIZE, recover_bag


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="recover_bag", description=__doc__.split("\n\n")[1])
    parser.add_argument("bag", help="bag directory (the recorder's output)")
    parser.add_argument("--chunk-size", type=int, default=DEFAULT_CHUNK_SIZE, help="chunk size of the rewritten file")
    parser.add_argument("--compression", default="zstd", choices=["zstd", "lz4", "none"])
    opts = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        report = recover_bag(opts.bag, chunk_size=opts.chunk_size, compression=opts.compression)
    except (FileNotFoundError, NotADirectoryError, ValueError, OSError) as exc:
        print(f"recover_bag: error: {exc}", file=sys.stderr)
        return 1
    except Exception as exc:  # mcap errors (e.g. not an MCAP file)
        print(f"recover_bag: error: {opts.bag}: {exc}", file=sys.stderr)
        return 1
    print(report)
    print(f"metadata: {report.metadata_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
