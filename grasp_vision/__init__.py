"""grasp_vision: robust three-finger grasps on unknown planar objects from one image.

The core modules (everything here but ``node`` and ``conversions``) import numpy, OpenCV and
SciPy only. Image conventions everywhere: (u, v) = (column, row), u right, v down, the centre
of the top-left pixel is (0, 0). A contact *direction* is the unit vector of the force the
finger applies, pointing into the material.
"""
