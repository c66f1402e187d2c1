"""What the tool measures: comparison metrics, line probes, the stencil's metrication error, benchmarks."""
