"""Workflows built on runs: campaigns on Dask, calibrations, the paper's reproduction."""
