"""What listens to a run's records: the log (recorder, encoder, plotted signals), the console, the
live view, the live response, installed plug-ins."""
