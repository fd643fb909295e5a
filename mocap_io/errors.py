"""One exception type for every malformed input file.

:mod:`mocap_io` imports nothing of the project, so its error is a plain :class:`ValueError`; the pipeline
treats it as bad input (:data:`pipeline.core.errors.BAD_INPUT`)."""
from __future__ import annotations

__all__ = ["MocapFormatError"]


class MocapFormatError(ValueError):
    """A file that cannot be read as the mocap export it claims to be.

    ``str(err)`` is one line naming the file, the row (1-based, as a spreadsheet shows it) when known,
    and the problem.
    """

    def __init__(self, path, problem: str, row: int | None = None):
        self.path = str(path)
        self.row = row
        self.problem = problem
        where = f"{self.path}, row {row}" if row is not None else self.path
        super().__init__(f"{where}: {problem}")

    def __reduce__(self):  # picklable across worker processes
        return (type(self), (self.path, self.problem, self.row))
