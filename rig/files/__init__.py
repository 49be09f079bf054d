"""Files people write and their units: rig files (with their channel list and revisions), protocol
files, the schema and the YAML loader."""
