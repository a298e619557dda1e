"""Seeing the block: the pinhole camera (projection, back-projection, pybullet matrices), its
calibration from the demonstrations of Table 1 with the positional deviation Δd it measures
(eq. 22), and the detection of the block centre in an image (mean of edge points, section 4.1).
"""
