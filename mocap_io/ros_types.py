"""The ROS message types the bag reader and writer know, in ``rosbags`` type stores (no ROS installed).

ROS 2 bags carry their types' definitions, ROS 1 bags always do; where a bag carries none, these stores
stand in. ``mocap4r2_msgs`` (MOCAP4ROS2, Apache-2.0) is no standard package, so its three messages are
registered here from their published interface definitions.
"""
from __future__ import annotations

import functools

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

__all__ = ["POSE_STAMPED", "TRANSFORM_STAMPED", "TF_MESSAGE", "ODOMETRY", "RIGID_BODIES", "MOCAP_TYPES",
           "typestore"]

POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
TRANSFORM_STAMPED = "geometry_msgs/msg/TransformStamped"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
ODOMETRY = "nav_msgs/msg/Odometry"
RIGID_BODIES = "mocap4r2_msgs/msg/RigidBodies"
#: the message types that carry rigid-body poses
MOCAP_TYPES = (POSE_STAMPED, TRANSFORM_STAMPED, TF_MESSAGE, ODOMETRY, RIGID_BODIES)

_MOCAP4R2 = {
    "mocap4r2_msgs/msg/Marker": "int8 USE_NAME=0\nint8 USE_INDEX=1\nint8 USE_BOTH=2\nint8 id_type\n"
                                "int32 marker_index\nstring marker_name\ngeometry_msgs/Point translation\n",
    "mocap4r2_msgs/msg/RigidBody": "string rigid_body_name\nmocap4r2_msgs/Marker[] markers\ngeometry_msgs/Pose pose\n",
    "mocap4r2_msgs/msg/RigidBodies": "std_msgs/Header header\nuint32 frame_number\n"
                                     "mocap4r2_msgs/RigidBody[] rigidbodies\n",
}
_TF_ROS1 = {TF_MESSAGE: "geometry_msgs/TransformStamped[] transforms\n"}


@functools.cache
def typestore(ros1: bool):
    """The type store for ROS 1 (Noetic) or ROS 2 (the latest distribution), with the mocap types added."""
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.LATEST)
    extra = {}
    for name, text in ({**_TF_ROS1, **_MOCAP4R2} if ros1 else _MOCAP4R2).items():
        if name not in store.types:
            extra.update(get_types_from_msg(text, name))
    if extra:
        store.register(extra)
    return store
