"""PyBullet bridge standing in for the stereo head and the hand (SPEC 4).

ROS-free cores: :mod:`objects` (specs, convex pieces, mass properties), :mod:`bodies`
(PyBullet bodies), :mod:`world` (table, cameras), :mod:`hands` / :mod:`hand_sim` (Barrett-type
hand), :mod:`finger_units` (two-finger-unit hand), :mod:`trajectories`, :mod:`library`
(built-in objects). PyBullet is imported only when a world is created. :mod:`node` is the ROS
node.
"""
