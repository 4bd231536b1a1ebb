"""The simulated test rack (thesis chapter 2): one module per physical topic, composed in :mod:`.dynamics`."""

from .params import RackNumeric, RackParams, rack_numeric

__all__ = ["RackNumeric", "RackParams", "rack_numeric"]
