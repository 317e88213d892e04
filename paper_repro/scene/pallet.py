"""Pallet entity: a 1.2 x 0.8 x 0.15 m box sliding on the floor (Sec. 7.1).

Like the robots it moves through slide x, slide y and hinge yaw joints. Floor friction is Coulomb
friction on those joints (MuJoCo ``frictionloss``): mu * m * g against sliding, and mu * m * g * r_mean
against turning, r_mean = 0.387 m being the mean distance of the footprint's points from its centre.
"""

from __future__ import annotations

from dm_control import composer, mjcf

from paper_repro import rules
from paper_repro.scene.planar import add_planar_joints

FLOOR_FRICTION = 2.0  # pallet-floor friction coefficient mu, calibrated with the robot's drive force
#   (4 N, scene/turtlebot.py): the 0.3 kg pallet resists with 5.9 N, halfway between one robot (4 N) and
#   two (8 N); the 0.1 kg pallet with 2.0 N. The paper's masses are this light only because the robots'
#   force is what separates "one cannot" from "two can" (Sec. 7.3); mu carries that ratio here.
MEAN_RADIUS = 0.387  # m, mean distance of the 1.2 x 0.8 m footprint from its centre
GRAVITY = 9.81
# Softness of the friction constraint: stiff enough that a force below the friction limit leaves the
# pallet still (creep well under 1 cm in 5 s), see tests/test_drive.py.
FRICTION_SOLREF = [0.005, 1.0]


class Pallet(composer.Entity):
    """The object to transport; ``mass`` in kg (0.1 for one robot, 0.3 for two: Sec. 7.2-7.3)."""

    def _build(self, mass: float = 0.1, name: str = "pallet") -> None:
        rules.check_non_negative("pallet_mass", mass)
        if mass == 0:
            raise ValueError("pallet_mass must be > 0, got 0")
        self._mjcf_root = mjcf.RootElement(model=name)
        lx, ly, lz = rules.PALLET_SIZE
        body = self._mjcf_root.worldbody.add("body", name="body", pos=[0, 0, 0])
        slide_friction = FLOOR_FRICTION * mass * GRAVITY
        self._joints = add_planar_joints(
            body,
            frictionloss=slide_friction,
            yaw_frictionloss=slide_friction * MEAN_RADIUS,
            solreffriction=FRICTION_SOLREF,
        )
        izz = mass * (lx**2 + ly**2) / 12
        body.add("inertial", pos=[0, 0, lz / 2], mass=mass, diaginertia=[izz, izz, izz])
        self._box = body.add(
            "geom",
            name="box",
            type="box",
            size=[lx / 2, ly / 2, lz / 2],
            pos=[0, 0, lz / 2],
            rgba=[0.72, 0.53, 0.3, 1],
            mass=0,
        )

    @property
    def mjcf_model(self) -> mjcf.RootElement:
        return self._mjcf_root

    @property
    def joints(self) -> tuple:
        """(x, y, yaw) joints."""
        return self._joints
