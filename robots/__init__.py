"""Robots as data: robot files (``<name>.toml`` beside this file, read by :mod:`robots.robot_file`), their
kinematics on Pinocchio (:mod:`robots.kinematics`), the robot in PyBullet with the world-frame arm model the
planners use (:mod:`robots.robot`), the arm and held-object collision checker (:mod:`robots.collision`) and
the sampled self-collision pairs (:mod:`robots.self_collision`).

PyBullet is imported once for the project, by :mod:`pipeline.core.bullet`; the planners
(:mod:`pipeline.planning`) never import it, and reach a robot only through its small protocols.
"""
