"""analysis: limit-cycle measurement, studies, plots and the aeroharvest command line."""

__version__ = "0.1.0"
