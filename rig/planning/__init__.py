"""The planner and the step types: a protocol becomes steps of segments, each segment a drive
program."""
