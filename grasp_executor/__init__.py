"""Grasp planner: finger configuration and capture-phase commands (SPEC 3.3, 3.4).

ROS-free so far: :mod:`capture` (paper B's direct-or-capture decision and conditions for
standing objects), :mod:`configuration` (Barrett closing lines and the finger-configuration
search), :mod:`geometry` (pixels to the table plane), :mod:`direct` (candidates to a direct
capture plan), :mod:`executor` (phase execution with close-until-contact) and :mod:`cli`
(``plan_capture``). The planner node comes with the rest of the planner issue.
"""
