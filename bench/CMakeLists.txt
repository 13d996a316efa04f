# Google Benchmark programs and whole-run scripts; see bench/README.md.
