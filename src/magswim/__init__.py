"""magswim: design, simulate and operate magnetically actuated miniature swimming robots.

The model is the lumped flap model of Valdastri, Sinibaldi et al., "A Novel
Magnetic Actuation System for Miniature Swimming Robots" (IEEE T-RO), Sec. III.
All values are SI inside the package.
"""

from .api import simulate
from .design import Design, load_design, save_design, update_design_file
from .errors import DesignError, DesignFileError, MagswimError, SimulationError
from .result import SimulationResult, load_result

__version__ = "0.1.0"

__all__ = [
    "Design", "DesignError", "DesignFileError", "MagswimError", "SimulationError", "SimulationResult",
    "load_design", "load_result", "save_design", "simulate", "update_design_file", "__version__",
]
