"""User-facing errors. The CLI turns each into one line on stderr and exit code 2."""


class UserError(Exception):
    """Base class for errors caused by what the user asked for, not by a bug."""


class ScenarioNotFound(UserError):
    """The scenario name is not in the catalogue."""


class InvalidNetwork(UserError):
    """A SUMO network (built or user-supplied) cannot be used."""
