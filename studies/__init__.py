"""Studies on top of the co-simulation: the paper's main job and report, sweeps, controller
design, benchmark, cross-tool comparison, metrics, plots and the docs' generated tables."""
