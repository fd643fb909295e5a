"""From a validated path to a motion in physics.

- :mod:`~pipeline.execution.retiming`: the path -> a time-parametrized :class:`Trajectory` (TOPP-RA, Ruckig);
- :mod:`~pipeline.execution.compliance`: the admittance that lets the held object give way in the passage;
- :mod:`~pipeline.execution.config`: :class:`ExecConfig`, and what a run reports;
- :mod:`~pipeline.execution.rig`, :mod:`~pipeline.execution.monitor`, :mod:`~pipeline.execution.verdict` and
  :mod:`~pipeline.execution.loop` (``execute()``): the physics run, what it watches, how it is judged;
- :mod:`~pipeline.execution.recorder` and :mod:`~pipeline.execution.video`: the execution's video.
"""
from pipeline.execution.config import ExecConfig, ExecutionMetrics, ExecutionReport, Phase
from pipeline.execution.loop import execute
from pipeline.execution.retiming import RetimeConfig, Trajectory, retime

__all__ = ["ExecConfig", "ExecutionMetrics", "ExecutionReport", "Phase", "execute", "RetimeConfig", "Trajectory",
           "retime"]
