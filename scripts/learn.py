#!/usr/bin/env python3
"""Learn a task's pose constraint and guiding TSRs from its demonstration (``lfd-learn``).

The code is in ``pipeline.cli.learn``; ``--help`` lists the options."""
import sys

from pipeline.cli.learn import main

if __name__ == "__main__":
    sys.exit(main())
