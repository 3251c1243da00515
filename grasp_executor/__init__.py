"""Grasp planner: finger configuration and capture-phase commands (SPEC 3.3, 3.4).

The planner core and its node are built by the grasp_executor issue; the package is
installed now so that the ament layout is complete.
"""
