"""What makes the dynamics hybrid: joint stops (one test of the link positions against the limits,
the stop torques and their one-sided constraints), environment contact, event location within a
step, and the step a stiff contact needs.
"""
