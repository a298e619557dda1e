"""gmm_grasp: replication library for "A method for robotic grasping based on improved
Gaussian mixture model" (UR3, pixel coordinates -> six joint angles).

Modules are imported explicitly (``from gmm_grasp import data``); importing the package
itself loads nothing heavy.
"""

__version__ = "0.1.0"
