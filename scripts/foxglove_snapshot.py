#!/usr/bin/env python3
"""Draw what a Foxglove user sees from a bridge MCAP file: the 3-D scene, the camera overlay, the curve.

    python scripts/bringup.py --foxglove --foxglove-mcap --rollouts 2     # writes <run dir>/foxglove.mcap
    python scripts/foxglove_snapshot.py RUN_DIR/foxglove.mcap docs/results/foxglove/snapshot.png

See :func:`bic_ros.experiments.figures.bridge_snapshot`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mcap.exceptions import McapError

from bic_ros.cli import ArgumentParser, existing_path
from bic_ros.experiments.figures import bridge_snapshot


def main(argv=None) -> int:
    p = ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("mcap", type=existing_path, help="an MCAP file of the Foxglove bridge")
    p.add_argument("out", type=Path, help="the PNG to write")
    args = p.parse_args(argv)
    if not args.mcap.is_file():
        print(f"foxglove_snapshot: {args.mcap} is not a file", file=sys.stderr)
        return 2
    try:
        print(bridge_snapshot(args.mcap, args.out))
    except (KeyError, ValueError, McapError) as err:  # not MCAP, or a file without the bridge's channels
        print(f"foxglove_snapshot: {args.mcap}: not a bridge recording ({err})", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
