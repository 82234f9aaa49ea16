"""``python -m benchmark.cases.library generate|check``."""

from __future__ import annotations

import argparse
import sys

from .check import CHECK_RTOL, check_library, count_byte_identical
from .definition import LIBRARY_DIR, LIBRARY_NAME
from .generate import library_cases, write_library

__all__ = ["main"]


def main(argv=None) -> int:
    """``python -m benchmark.cases.library generate|check [--dir DIR]``."""
    parser = argparse.ArgumentParser(prog="python -m benchmark.cases.library",
                                     description=f"Generate or check {LIBRARY_NAME}.")
    parser.add_argument("action", choices=("generate", "check"),
                        help="generate: write the case files and solve the reference table; "
                             "check: verify the generator reproduces the case files (no solve)")
    parser.add_argument("--dir", default=None, help=f"library directory (default {LIBRARY_DIR})")
    args = parser.parse_args(argv)
    if args.action == "check":
        bad = check_library(args.dir)
        for changes in bad.values():
            for change in changes:
                print(f"differs: {change}", file=sys.stderr)
        total = len(library_cases())
        identical = count_byte_identical(args.dir)
        print(f"{total - len(bad)} of {total} case files reproduced (every value; floats to "
              f"{CHECK_RTOL:g} relative); {identical} of {total} byte for byte")
        return 1 if bad else 0
    rows = write_library(args.dir)
    print(f"wrote {len(rows)} cases and reference.csv, reference.json under "
          f"{args.dir or LIBRARY_DIR}")
    return 0
