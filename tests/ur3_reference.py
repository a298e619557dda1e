"""Facts about the example-robot-data UR3 URDF that several test modules check against.

Written out by hand from the URDF (not read from gmm_grasp), so the tests stay an independent
specification of what the loader and the viewer must find.
"""

#: URDF link name -> stem of its visual/collision mesh file (meshes/ur3/{visual,collision}/<stem>.*)
UR3_MESH_LINKS = {
    "base_link": "base",
    "shoulder_link": "shoulder",
    "upper_arm_link": "upperarm",
    "forearm_link": "forearm",
    "wrist_1_link": "wrist1",
    "wrist_2_link": "wrist2",
    "wrist_3_link": "wrist3",
}
