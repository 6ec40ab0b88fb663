"""System level of the snake co-simulation: FMU build helpers, the SSP wiring, the fmpy master."""
__version__ = "0.1.0"
