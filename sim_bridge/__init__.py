"""PyBullet bridge standing in for the stereo head and the hand (SPEC 4).

ROS-free cores: :mod:`objects` (specs, convex pieces), :mod:`bodies` (PyBullet bodies),
:mod:`world` (table, cameras), :mod:`hand_urdf` / :mod:`hand_sim` (Barrett-type hand),
:mod:`finger_units` (two-finger-unit hand), :mod:`trajectories`, :mod:`library` and
:mod:`population` (objects), :mod:`plan_capture` (the ``plan_capture`` tool). PyBullet is
imported only when a world is created. :mod:`node` is the ROS node, :mod:`trials`
``run_trials``.
"""
