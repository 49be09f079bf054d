"""A run put together: the backend opened, the vibrometer set up, the log named, the supervisor of
hardware runs, the device checks."""
