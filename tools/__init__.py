"""The zencbf command line: launcher, router, recorder, replay, viewer, reports, benchmarks."""
