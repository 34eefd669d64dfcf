"""Plots and animations. matplotlib is imported only inside this package; nothing
else in magswim imports it."""

from .. import _lazy_submodules  # noqa: E402

__getattr__ = _lazy_submodules(__name__, ('animation', 'calibration_plots', 'figures', 'plots', 'style'), globals())
