"""knit_bench: the `knit bench` benchmarks (accuracy, perf, effects, latency). Pure library plus the latency
bench's ROS probe; speed claims are ratios against a baseline measured in the same run."""
