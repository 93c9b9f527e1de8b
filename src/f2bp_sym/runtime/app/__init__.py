"""Application layer: scenario files, the f2bp command line, run files, plots."""
