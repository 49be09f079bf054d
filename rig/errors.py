"""Errors a person can fix by changing what they typed: printed as one line (exit status 2)."""


class UsageError(Exception):
    """A mistake on the command line or in what a command was asked to do."""


class IncompleteError(Exception):
    """Work that stopped part-way (a full disk, a folder another campaign holds, a calibration
    run that did not complete): printed as one line; exit status ``status`` (4, or 130 for an
    interrupted run, 3 for an error, as ``rig run``'s); what was finished is kept."""

    def __init__(self, message: str, status: int = 4) -> None:
        super().__init__(message)
        self.status = status
