"""Pallet entity: a 1.2 x 0.8 x 0.15 m box sliding on the floor (Sec. 7.1).

Like the robots it moves through slide x, slide y and hinge yaw joints. Floor friction is Coulomb
friction on those joints (MuJoCo ``frictionloss``): mu * m * g against sliding, and mu * m * g * r_mean
against turning, r_mean = 0.387 m being the mean distance of the footprint's points from its centre.

The paper's masses (0.1 kg for one robot, 0.3 kg for two; Sec. 7.1) name the two pallets here,
``PALLETS``; what each is physically follows from the paper's premise, "a single robot can push a
lightweight pallet ... but cannot push a heavyweight pallet" (Sec. 7.1, 7.3):
- The light pallet is the paper's 0.1 kg body with floor friction mu = 2.0 (1.96 N): one robot pushes it
  at 0.97 m/s and can steer it while pushing.
- The heavy pallet weighs 60 kg and resists sliding with 22.9 N, 1.5 robots' push (one falls 7.6 N short,
  two have 7.6 N to spare: mu = 0.039, a loaded pallet on rollers rather than on bare concrete). A 0.3 kg
  body cannot resist a 1.55 kg robot that rams it at 1 m/s, whatever its friction: each ram hands it
  about 1.55 N s, and friction below two robots' push lets it slide a little every time, metres over an
  episode (the old scene: 4.4 m in 60 s, ``python -m paper_repro probe-pallet``). Inertia and an
  inelastic contact are what keep a real loaded pallet still under a bump; 60 kg is about the least that
  holds it under 0.10 m against every probe of tests/test_drive.py while two robots still push it 1.5 m
  in 5 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from dm_control import composer, mjcf

from paper_repro import rules
from paper_repro.scene.planar import add_planar_joints
from paper_repro.scene.turtlebot import DRIVE_FORCE

GRAVITY = 9.81
MEAN_RADIUS = 0.387  # m, mean distance of the 1.2 x 0.8 m footprint from its centre
# Softness of the friction constraint: stiff enough that a force below the friction limit leaves the
# pallet still (creep well under 1 cm in 5 s), see tests/test_drive.py.
FRICTION_SOLREF = [0.005, 1.0]
# Contacts of the pallet with the robots: soft and overdamped, like a rubber-faced load, so a robot
# driving into it is stopped inelastically over ~0.1 s instead of bouncing off within one 0.02 s step.
# With MuJoCo's default (0.02 s, damping ratio 1) a ram bounces and the worst ramming probe moves the
# heavy pallet 0.23 m in 60 s; with this one 0.067 m. The price: a 15 N push compresses the contact by
# 6 mm (0.3 mm by default), a 1 m/s impact by 37 mm (20 mm by default, at this physics step).
HEAVY_CONTACT = {
    "solref": [0.1, 2.0],  # time constant s, damping ratio
    "solmix": 1e3,  # the pallet's solref wins against the robots' default (the walls' larger one wins)
}


@dataclass(frozen=True)
class PalletPhysics:
    """A pallet of the paper as simulated."""

    name: str
    """``light`` or ``heavy``."""
    mass: float
    """kg."""
    friction: float
    """N of Coulomb floor friction against sliding (times ``MEAN_RADIUS`` against turning)."""
    contact: dict = field(default_factory=dict)
    """Attributes of its geom for its contacts (MuJoCo's default when empty)."""


PALLETS = {  # the paper's mass (kg, Sec. 7.1) -> the pallet it names here (module docstring)
    0.1: PalletPhysics("light", mass=0.1, friction=2.0 * 0.1 * GRAVITY),
    0.3: PalletPhysics("heavy", mass=60.0, friction=1.5 * DRIVE_FORCE, contact=HEAVY_CONTACT),
}


def pallet_physics(mass: float) -> PalletPhysics:
    """The pallet named by the paper's ``mass``; ``ValueError`` naming ``pallet_mass`` for another one."""
    for label, physics in PALLETS.items():
        if isinstance(mass, int | float) and math.isclose(mass, label):
            return physics
    names = " or ".join(f"{label} ({physics.name})" for label, physics in PALLETS.items())
    raise ValueError(f"pallet_mass must be one of {names}, the paper's two pallets; got {mass!r}")


class Pallet(composer.Entity):
    """The object to transport; ``mass``: the paper's mass in kg, 0.1 (light, for one robot) or 0.3
    (heavy, for two: Sec. 7.2-7.3), simulated as ``PALLETS[mass]``."""

    def _build(self, mass: float = 0.1, name: str = "pallet") -> None:
        physics = pallet_physics(mass)
        self._mjcf_root = mjcf.RootElement(model=name)
        lx, ly, lz = rules.PALLET_SIZE
        body = self._mjcf_root.worldbody.add("body", name="body", pos=[0, 0, 0])
        self._joints = add_planar_joints(
            body,
            frictionloss=physics.friction,
            yaw_frictionloss=physics.friction * MEAN_RADIUS,
            solreffriction=FRICTION_SOLREF,
        )
        izz = physics.mass * (lx**2 + ly**2) / 12
        body.add("inertial", pos=[0, 0, lz / 2], mass=physics.mass, diaginertia=[izz, izz, izz])
        self._box = body.add(
            "geom",
            name="box",
            type="box",
            size=[lx / 2, ly / 2, lz / 2],
            pos=[0, 0, lz / 2],
            rgba=[0.72, 0.53, 0.3, 1],
            mass=0,
            **physics.contact,
        )

    @property
    def mjcf_model(self) -> mjcf.RootElement:
        return self._mjcf_root

    @property
    def joints(self) -> tuple:
        """(x, y, yaw) joints."""
        return self._joints
