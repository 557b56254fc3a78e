"""How the plant is advanced between two samples: the integrators' option objects (RK4,
Exponential, Adaptive) and their step rule, the one RK4 step and the DOP853 helper, the
exponential maps and the fused stage maps, and the period stepper that runs a control period
(refined where a stop or a contact acts).
"""
