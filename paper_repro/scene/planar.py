"""The planar base shared by the robots and the pallet: slide x, slide y and hinge yaw (world axes)."""

from __future__ import annotations

from dm_control import mjcf


def add_planar_joints(body: mjcf.Element, **joint_attributes: object) -> tuple:
    """Add the (x, y, yaw) joints to ``body``; ``joint_attributes`` (e.g. ``frictionloss``) go to all three,
    a ``yaw_`` prefix sends one to the hinge alone (``yaw_frictionloss``)."""
    shared = {k: v for k, v in joint_attributes.items() if not k.startswith("yaw_")}
    yaw = {
        **shared,
        **{k.removeprefix("yaw_"): v for k, v in joint_attributes.items() if k.startswith("yaw_")},
    }
    return (
        body.add("joint", name="x", type="slide", axis=[1, 0, 0], **shared),
        body.add("joint", name="y", type="slide", axis=[0, 1, 0], **shared),
        body.add("joint", name="yaw", type="hinge", axis=[0, 0, 1], **yaw),
    )
