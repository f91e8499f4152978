"""Figure scripts: each measures what a page of docs/ or BENCHMARKS.md cites and prints it
(`python -m tools.figures.NAME --help`). Benchmarks, never tests: ratios side by side in one
run, medians after a warm-up, the machine named (vkparallax.bench.harness)."""
