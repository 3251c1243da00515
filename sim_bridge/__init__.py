"""PyBullet bridge standing in for the stereo head and the hand (SPEC 4).

The world, cameras and hand are built by the sim_bridge issue; the package is installed
now so that the ament layout is complete.
"""
