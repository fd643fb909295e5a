"""Learning the constraints from one demonstration (Li & Berenson 2016, Section 4).

- :mod:`~pipeline.learning.demonstration`: a take -> a filtered demonstration in the reference frame;
- :mod:`~pipeline.learning.pose_constraint`: the object's orientation constraint (Random Volume Descent);
- :mod:`~pipeline.learning.exploration`: samples around every demonstrated pose, and their connectivity;
- :mod:`~pipeline.learning.segmentation`: the feasible-sample ratio cut into segments;
- :mod:`~pipeline.learning.guiding`: one guiding TSR per segment;
- :mod:`~pipeline.learning.learn`: ``learn()``, the stage, and ``LearnedConstraints``;
- :mod:`~pipeline.learning.cache`: the stage cache (learn once per demonstration, settings and code);
- :mod:`~pipeline.learning.reachability`: can the robot reach the learned TSRs?
"""
