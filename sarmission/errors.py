"""The exceptions sarmission raises for things a user can fix.

Every error names what is wrong and how to fix it, in one line, so the CLI can
print it as is and exit with a code (2 for bad input or an infeasible plan, 1
for a link or vehicle failure). Anything else escaping the library is a bug.
"""

from __future__ import annotations


class SarmissionError(Exception):
    """Base class: a user-facing failure with a one-line message."""

    exit_code = 2


class ScenarioError(SarmissionError, ValueError):
    """Bad user input: names the field, what is wrong, and the fix."""

    def __init__(self, field: str, problem: str, fix: str = "") -> None:
        self.field = field
        self.problem = problem
        self.fix = fix
        message = f"{field}: {problem}"
        if fix:
            message += f"; {fix}"
        super().__init__(message)


class PlanningError(SarmissionError):
    """The input is valid but no acceptable plan exists (unreachable cells,
    turn radius too large for the area, mission over the item limit, ...)."""

    def __init__(self, cause: str, fix: str = "") -> None:
        self.cause = cause
        self.fix = fix
        super().__init__(f"{cause}; {fix}" if fix else cause)


class LinkError(SarmissionError):
    """Talking to the vehicle failed: no vehicle, refused upload, bad read-back."""

    exit_code = 1
