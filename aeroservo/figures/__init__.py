"""Figures: every matplotlib plot of the library's results, in one place.

Analyses never import this package; it imports only their result types. matplotlib is
imported inside each plotting function, so importing this package stays cheap.
"""

from aeroservo.figures.closed_loop import plot_flutter_open_closed
from aeroservo.figures.flutter import plot_flutter
from aeroservo.figures.histories import plot_march_histories
from aeroservo.figures.rootlocus import plot_root_locus, plot_wing_gain_locus, plot_wing_speed_locus

__all__ = [
    "plot_flutter",
    "plot_flutter_open_closed",
    "plot_march_histories",
    "plot_root_locus",
    "plot_wing_gain_locus",
    "plot_wing_speed_locus",
]
