"""The run: the engine, the drive programs it plays, the record stream and its records, the
metadata, prompts, signals and outcomes."""
