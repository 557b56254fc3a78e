"""Dry friction: the stick-slip law and the stepper that locks and releases sticking joints and
motors.
"""
