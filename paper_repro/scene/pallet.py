"""Pallet entity: a 1.2 x 0.8 x 0.15 m box sliding on the floor (Sec. 7.1).

Like the robots it moves through slide x, slide y and hinge yaw joints. Floor friction is mu * m * g
against sliding and mu * m * g times a radius against turning, in one of two models (``FLOOR_FRICTIONS``):
- ``axes`` (the scene's default and the runs of the earlier default): friction on those joints (MuJoCo
  ``frictionloss``), each slide on its own,
  the radius r_mean = 0.387 m, the mean distance of the footprint's points from its centre.
  The sliding friction is a square, not a circle: a push at angle phi to the world's x axis moves the
  pallet only if its larger component beats mu * m * g, and it moves along that axis alone. Two robots
  side by side push the heavy pallet 1.59 m in 5 s along x, 0.51 m with the pair turned by 20 degrees
  and 0.06 m by 30 degrees; along the diagonal, where 1.41 * mu * m * g is needed, not at all.
- ``isotropic``: Coulomb's friction, the same in every direction: one contact of a small foot at the
  pallet's centre with the floor, the foot on a slide z joint that its weight presses down, in an elliptic
  cone (MuJoCo ``cone="elliptic"``, for the whole model) with sliding friction mu * m * g and turning
  friction mu * m * g * r_blocks (``condim`` 4). That cone is the ellipsoidal limit surface of planar
  pushing (Lee and Cutkosky 1991; Howe and Cutkosky 1996): sliding and turning share one budget, so a push
  at one end turns and slides a pallet that a push at its centre cannot move. r_blocks = 0.543 m, the mean
  distance of a pallet's nine support blocks from its centre. Sliding and turning in one budget also let
  one robot walk the heavy pallet of 22.9 N by pushing near a corner: with the footprint's radius, 0.387 m,
  one robot alone took it to the goal from 7 of the 200 test starts (the learned heavy-pallet check allows
  2%), with the blocks' from 6. So on this floor the heavy pallet's sliding friction is ``ONE_ROBOT_HOLD``,
  25.3 N, the least that no push of one robot (15.2 N at most, at most 0.721 m from the centre) overcomes
  anywhere; two robots keep 5.1 N to spare (docs/heavy_pallet.md).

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

FLOOR_FRICTIONS = ("axes", "isotropic")
DEFAULT_FLOOR_FRICTION = "axes"  # the scene's; config/paper.yaml's calibrated default is isotropic
FOOT_RADIUS = 0.01  # m
FOOT_SHARE = 1e-3  # isotropic: the box's share of the mass; the foot bears the rest (0.999 of the friction)

GRAVITY = 9.81
MEAN_RADIUS = 0.387  # m, mean distance of the 1.2 x 0.8 m footprint from its centre
# m: mean distance of a pallet's nine support blocks (corners, edge midpoints, centre) from its centre,
# the turning radius of the isotropic floor friction
BLOCKS = [(x, y) for x in (-0.6, 0.0, 0.6) for y in (-0.4, 0.0, 0.4)]
BLOCK_RADIUS = sum(math.hypot(x, y) for x, y in BLOCKS) / len(BLOCKS)
CORNER_RADIUS = math.hypot(0.6, 0.4)  # m: the farthest a push can act from the pallet's centre
# N: on the isotropic floor, the least sliding friction that one robot's push (DRIVE_FORCE at most, at most
# CORNER_RADIUS from the centre) cannot overcome anywhere: (F / f)^2 + (F r / (f BLOCK_RADIUS))^2 <= 1
ONE_ROBOT_HOLD = DRIVE_FORCE * math.hypot(1.0, CORNER_RADIUS / BLOCK_RADIUS)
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
    """N of floor friction against sliding on the ``axes`` floor (times ``MEAN_RADIUS`` against turning)."""
    contact: dict = field(default_factory=dict)
    """Attributes of its geom for its contacts (MuJoCo's default when empty)."""
    isotropic_friction: float | None = None
    """N against sliding on the isotropic floor where it is not ``friction`` (times ``BLOCK_RADIUS``
    against turning; module docstring)."""

    def sliding_friction(self, floor_friction: str) -> float:
        """N of floor friction against sliding on ``floor_friction``."""
        if floor_friction == "isotropic" and self.isotropic_friction is not None:
            return self.isotropic_friction
        return self.friction


PALLETS = {  # the paper's mass (kg, Sec. 7.1) -> the pallet it names here (module docstring)
    0.1: PalletPhysics("light", mass=0.1, friction=2.0 * 0.1 * GRAVITY),
    0.3: PalletPhysics(
        "heavy",
        mass=60.0,
        friction=1.5 * DRIVE_FORCE,
        contact=HEAVY_CONTACT,
        isotropic_friction=ONE_ROBOT_HOLD,
    ),
}


def check_floor_friction(floor_friction: str) -> str:
    """``floor_friction`` itself; ``ValueError`` naming it unless one of ``FLOOR_FRICTIONS``."""
    if floor_friction not in FLOOR_FRICTIONS:
        raise ValueError(f"floor_friction must be one of {FLOOR_FRICTIONS}, got {floor_friction!r}")
    return floor_friction


def pallet_physics(mass: float) -> PalletPhysics:
    """The pallet named by the paper's ``mass``; ``ValueError`` naming ``pallet_mass`` for another one."""
    for label, physics in PALLETS.items():
        if isinstance(mass, int | float) and math.isclose(mass, label):
            return physics
    names = " or ".join(f"{label} ({physics.name})" for label, physics in PALLETS.items())
    raise ValueError(f"pallet_mass must be one of {names}, the paper's two pallets; got {mass!r}")


class Pallet(composer.Entity):
    """The object to transport; ``mass``: the paper's mass in kg, 0.1 (light, for one robot) or 0.3
    (heavy, for two: Sec. 7.2-7.3), simulated as ``PALLETS[mass]``; ``floor_friction``: how the floor
    holds it (``FLOOR_FRICTIONS``, module docstring)."""

    def _build(
        self, mass: float = 0.1, floor_friction: str = DEFAULT_FLOOR_FRICTION, name: str = "pallet"
    ) -> None:
        physics = pallet_physics(mass)
        check_floor_friction(floor_friction)
        self._mjcf_root = mjcf.RootElement(model=name)
        self._floor_contact = None
        lx, ly, lz = rules.PALLET_SIZE
        body = self._mjcf_root.worldbody.add("body", name="body", pos=[0, 0, 0])
        izz = physics.mass * (lx**2 + ly**2) / 12
        if floor_friction == "axes":
            self._joints = add_planar_joints(
                body,
                frictionloss=physics.friction,
                yaw_frictionloss=physics.friction * MEAN_RADIUS,
                solreffriction=FRICTION_SOLREF,
            )
            body.add("inertial", pos=[0, 0, lz / 2], mass=physics.mass, diaginertia=[izz, izz, izz])
        else:
            self._joints = add_planar_joints(body)
            # The box keeps its yaw inertia; the load that presses on the floor is a foot that slides
            # vertically alone, so the robots' contacts with the box (which has no vertical freedom)
            # cannot press it down harder than its weight.
            body.add("inertial", pos=[0, 0, lz / 2], mass=FOOT_SHARE * physics.mass, diaginertia=[izz] * 3)
            foot = body.add("body", name="foot", pos=[0, 0, FOOT_RADIUS])
            foot.add("joint", name="z", type="slide", axis=[0, 0, 1])
            foot.add("inertial", pos=[0, 0, 0], mass=(1 - FOOT_SHARE) * physics.mass, diaginertia=[1e-6] * 3)
            foot_geom = foot.add(  # touches the floor alone, through the arena's contact pair
                "geom", name="foot", type="sphere", size=[FOOT_RADIUS], contype=0, conaffinity=0, mass=0,
                rgba=[0, 0, 0, 0],
            )  # fmt: skip
            mu = physics.sliding_friction(floor_friction) / (physics.mass * GRAVITY)
            self._floor_contact = {
                "geom": foot_geom,
                "friction": [mu, mu, mu * BLOCK_RADIUS, 0.0, 0.0],  # sliding x2, turning, rolling x2
            }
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

    @property
    def floor_contact(self) -> dict | None:
        """``Warehouse.hold_on_floor``'s arguments for the isotropic floor friction (None: ``axes``)."""
        return self._floor_contact
