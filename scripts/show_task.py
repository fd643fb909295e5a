#!/usr/bin/env python3
"""Render a task's scene off-screen to a PNG (``lfd-show``).

The code is in ``pipeline.cli.show_task``; ``--help`` lists the options."""
import sys

from pipeline.cli.show_task import main

if __name__ == "__main__":
    sys.exit(main())
