# Benchmarks: throughput (bench_throughput) and run time against error (scripts).
