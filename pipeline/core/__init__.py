"""The ground floor of the pipeline: what every stage uses and nothing stage-specific.

:mod:`~pipeline.core.errors` (the one exception hierarchy), :mod:`~pipeline.core.paths` (the user cache's
place), :mod:`~pipeline.core.diskcache` (the one keyed disk cache), :mod:`~pipeline.core.tables` (TOML
files in and out), :mod:`~pipeline.core.bullet` (PyBullet, imported once), :mod:`~pipeline.core.quiet`
(C-level output silenced), :mod:`~pipeline.core.processes` (how helper processes start),
:mod:`~pipeline.core.convex` (CoACD, cached), :mod:`~pipeline.core.sources` (which files a result
depends on) and :mod:`~pipeline.core.tsr` (Task Space Regions, shared by learning and planning).
It imports only :mod:`mocap_io` (transforms, atomic writes) from the project.
"""
