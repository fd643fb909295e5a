#!/usr/bin/env python3
"""The video encoding cost, H.264 against mp4v on the same frames.

The code is in ``pipeline.benchmarks.cli.video``; ``--help`` lists the options."""
import sys

from pipeline.benchmarks.cli.video import main

if __name__ == "__main__":
    sys.exit(main())
