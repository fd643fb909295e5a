#!/usr/bin/env python3
"""Regenerate the two example user tasks in ``tasks/examples/`` (meshes, task files, demonstrations).

The code is in ``pipeline.cli.make_examples``; ``--help`` lists the options."""
import sys

from pipeline.cli.make_examples import main

if __name__ == "__main__":
    sys.exit(main())
