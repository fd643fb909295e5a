#!/usr/bin/env python3
"""Start a task of your own from a demonstration and two meshes (``lfd-new-task``).

The code is in ``pipeline.cli.new_task``; ``--help`` lists the options."""
import sys

from pipeline.cli.new_task import main

if __name__ == "__main__":
    sys.exit(main())
