"""User errors: a value, file or name the user gave that cannot be used.

`tqbot` prints any of them as one ``tqbot: error: …`` line and exits 2; raise a subclass (with
a message naming the offending value) rather than a bare ValueError for anything a user can
get wrong.
"""


class UserError(ValueError):
    """Something the user gave cannot be used; the message says what and why."""


class ScenarioError(ValueError):
    """A scenario value that cannot describe a real robot or simulation (`tqbot` prints it as
    one ``tqbot: scenario error:`` line and exits 2). Defined here, without Drake, so that the
    Drake-free on-robot bridge raises the same error for its part of the scenario."""


__all__ = ["UserError", "ScenarioError"]
