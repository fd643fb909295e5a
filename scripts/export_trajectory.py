#!/usr/bin/env python3
"""A run's trajectory as a ROS 2 bag and a FollowJointTrajectory goal (``lfd-export-trajectory``).

The code is in ``pipeline.cli.export_trajectory``; ``--help`` lists the options."""
import sys

from pipeline.cli.export_trajectory import main

if __name__ == "__main__":
    sys.exit(main())
