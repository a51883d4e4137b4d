"""Errors of the pipeline and the exit status each one means.

UserError (exit 2): something the user can fix — a bad case file, a missing input
file, an impossible request. Its message names the file and the key.
StageError (exit 1): a computation failed (e.g. a diverging coupling); its
message names the stage and, where it applies, the iteration.
"""

from __future__ import annotations


class UserError(Exception):
    """A mistake in what the user asked for; exit status 2."""

    exit_status = 2


class CaseError(UserError):
    """A case file that does not validate: one line per problem."""

    def __init__(self, path, problems: list[str]):
        self.path = str(path)
        self.problems = list(problems)
        lines = "\n".join(f"{self.path}: {p}" for p in self.problems)
        super().__init__(f"{len(self.problems)} problem(s) in case file {self.path}:\n{lines}")

    def __reduce__(self):  # rebuilt from its own arguments when it comes back from a worker process
        return type(self), (self.path, self.problems)


class StageError(Exception):
    """A stage failed while computing; exit status 1."""

    exit_status = 1
