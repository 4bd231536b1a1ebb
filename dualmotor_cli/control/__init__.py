"""The controller of thesis chapter 4: velocity estimate, PI, position P, torque feed-forward."""

from .params import PRESETS, ControllerNumeric, ControllerParams, controller_numeric

__all__ = ["PRESETS", "ControllerNumeric", "ControllerParams", "controller_numeric"]
