"""What a run leaves for people: :mod:`~pipeline.outputs.html_report` (``report.html``),
:mod:`~pipeline.outputs.plots` (the paper's Fig. 5), :mod:`~pipeline.outputs.recording` (a Rerun
recording) and :mod:`~pipeline.outputs.tsr_export` (the constraints as standard TSR files).
"""
