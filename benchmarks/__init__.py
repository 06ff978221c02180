"""Research tools and benchmarks, each run as `python -m benchmarks.<name>`."""
