"""Grasp planner (SPEC 3.3, 3.4), ROS-free except :mod:`node`.

:mod:`hands` (the hands' models), :mod:`outline` (outline geometry), :mod:`geometry` (pixels
to the table plane), :mod:`configuration` (Barrett closing lines and the finger-configuration
search), :mod:`direct` (candidates to a Barrett plan), :mod:`hand_search` (the hand's own
search when no candidate is reachable), :mod:`baselines`, :mod:`capture` and :mod:`standing`
(paper B's direct-or-capture decision, conditions and phases for standing objects),
:mod:`executor` (phase execution). Imports only :mod:`grasp_vision`, never the simulator.
"""
