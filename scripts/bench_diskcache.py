#!/usr/bin/env python3
"""The keyed disk cache against joblib.Memory on the same job (CoACD pieces of a concave mesh).

The code is in ``pipeline.benchmarks.cli.diskcache``; ``--help`` lists the options."""
import sys

from pipeline.benchmarks.cli.diskcache import main

if __name__ == "__main__":
    sys.exit(main())
