"""The UR3 and its gripper: forward kinematics and Jacobians in the controller's base frame
(standard DH), the example-robot-data URDF loaded into pybullet with its meshes, and the geometry
of the single-actuator three-finger gripper.

Knows nothing of the simulation, the experiments or the book.
"""
