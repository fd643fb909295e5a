#!/usr/bin/env python3
"""One demonstration in, the PR2 doing the task out, with a video (also installed as ``lfd-run``).

The code is in ``pipeline.cli.run_task``; ``--help`` lists the options."""
import sys

from pipeline.cli.run_task import main

if __name__ == "__main__":
    sys.exit(main())
