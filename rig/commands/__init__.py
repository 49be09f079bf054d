"""The ``rig`` verbs: one module each, with ``main(args) -> int`` (``rig.cli`` parses and
dispatches). Errors a person can fix are raised as :class:`rig.errors.UsageError` (or a
project error) and printed as one line, never as a traceback."""
