"""Benchmarks for `neckstudy bench`: each section compares the project's path with a naive baseline
run in the same process and returns its figures as a dict."""
