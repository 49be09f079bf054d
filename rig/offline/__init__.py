"""Work on logs after the run: analysis, recovery, replay, and the open-loop simulation."""
