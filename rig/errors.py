"""Errors a person can fix by changing what they typed: printed as one line (exit status 2)."""


class UsageError(Exception):
    """A mistake on the command line or in what a command was asked to do."""


class IncompleteError(Exception):
    """Work that stopped part-way for a reason a person can fix (a full disk, a folder another
    campaign holds): printed as one line, exit status 4; what was finished is kept."""
