"""Plots and animations. matplotlib is imported only inside this package; nothing
else in magswim imports it."""
