"""Errors a person can fix by changing what they typed: printed as one line (exit status 2)."""


class UsageError(Exception):
    """A mistake on the command line or in what a command was asked to do."""
