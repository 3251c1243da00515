"""Grasp planner: finger configuration and capture-phase commands (SPEC 3.3, 3.4).

So far: :mod:`capture`, paper B's direct-or-capture decision and its conditions for standing
objects, and :mod:`cli` (``plan_capture``). The Barrett finger configuration and the planner
node come with the rest of the planner issue.
"""
