"""analysis: limit-cycle measurement, studies, plots and the aeroharvest command line."""

import aero_struct  # noqa: F401  first, so that it sets the BLAS threads before numpy loads

__version__ = "0.1.0"
