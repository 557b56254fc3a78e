"""Many runs advanced together: simulate_batch, the batch's sample loop, the free-motion pass over
all members (one parallel Pinocchio call per right-hand side), the per-member steppers, sensors
and controllers, and the batch result.
"""
