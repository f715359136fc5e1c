"""The application: the `clamber` command, config composition, benchmarks and pictures."""
