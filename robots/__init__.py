"""Robots as data: robot files, their kinematics on Pinocchio, the PyBullet robot and the arm collision checker.

The only package besides the task scene builders that talks to PyBullet.
"""
