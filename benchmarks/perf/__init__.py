"""Speed benchmarks: env steps, updates, training throughput, logging and measurement costs."""
