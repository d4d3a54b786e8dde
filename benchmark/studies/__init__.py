"""Studies that write result files: open questions, equivalence, timings, thresholds, perf."""
