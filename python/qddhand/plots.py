"""The old name of :mod:`qddhand.plot` (figure helpers), kept so earlier scripts still import;
new code uses ``qddhand.plot``."""

from .plot import figure, line_plot, new_figure, save

__all__ = ["new_figure", "figure", "save", "line_plot"]
