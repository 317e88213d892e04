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

Beyond the paper, the heavy pallet's rule for three and four robots (``PALLETS`` 0.6 and 1.0, isotropic
floor only): a pallet that N - 1 robots cannot move anywhere and N side by side can. On the heavy
pallet's floor two robots could beat three's push: pushing obliquely at corners (the contact's friction
lets a push lean 45 degrees from a face's normal) their strongest wrench is 47.2 N against three's
45.7 N, because the blocks' turning radius (0.543 m) is shorter than the corners' lever (0.721 m). So these
pallets rest on their four corner blocks, turning radius ``CORNER_RADIUS``, and their sliding friction is
``TEAM_HOLD[N - 1]``, the strongest push of N - 1 robots (``paper_repro.probes.strongest_push``):
40.2 N for three robots (they keep 5.5 N to spare), 57.6 N for four (3.4 N to spare). N - 1 robots
ramming in step hand the pallet N - 1 times one robot's momentum, so 60 kg no longer holds it: each
weighs the least multiple of 60 kg that holds it under 0.10 m against every probe of N - 1 robots
(tests/test_many_robots.py), 240 kg for three robots and 360 kg for four. With so little to spare N
robots push it slowly: side by side from rest, three move theirs 1.2 m in 10 s, four 0.54 m.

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
# N: on the isotropic floor with the corners' turning radius, the strongest push of k robots (each at most
# DRIVE_FORCE, leaning at most 45 degrees from a face's normal, no two overlapping on a face), from
# ``paper_repro.probes.strongest_push`` rounded up to 0.1 N (tests/test_many_robots.py searches again)
TEAM_HOLD = {2: 40.2, 3: 57.6}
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
    """``light``, ``heavy``, or beyond the paper ``3-robot`` and ``4-robot``."""
    mass: float
    """kg."""
    friction: float | None
    """N of floor friction against sliding on the ``axes`` floor (times ``MEAN_RADIUS`` against turning);
    None: the pallet is defined on the isotropic floor only."""
    contact: dict = field(default_factory=dict)
    """Attributes of its geom for its contacts (MuJoCo's default when empty)."""
    isotropic_friction: float | None = None
    """N against sliding on the isotropic floor where it is not ``friction`` (times ``turning_radius``
    against turning; module docstring)."""
    turning_radius: float = BLOCK_RADIUS
    """m: on the isotropic floor, its turning friction over its sliding friction (where its load rests)."""
    num_robots: int = 1
    """The robots it is built for: one fewer cannot move it (the light pallet: one robot moves it)."""

    def sliding_friction(self, floor_friction: str) -> float:
        """N of floor friction against sliding on ``floor_friction``; ``ValueError`` naming both where the
        pallet is not defined on that floor."""
        if floor_friction == "isotropic" and self.isotropic_friction is not None:
            return self.isotropic_friction
        if self.friction is None:
            raise ValueError(
                f"the {self.name} pallet is defined on the isotropic floor only, got floor_friction "
                f"{floor_friction!r}"
            )
        return self.friction


# The paper's mass (kg, Sec. 7.1) -> the pallet it names here (module docstring); beyond the paper, 0.6 and
# 1.0 label the pallets of three and four robots (0.1 N (N + 1) / 2, the paper's two extended): labels, not
# masses
PALLETS = {
    0.1: PalletPhysics("light", mass=0.1, friction=2.0 * 0.1 * GRAVITY),
    0.3: PalletPhysics(
        "heavy",
        mass=60.0,
        friction=1.5 * DRIVE_FORCE,
        contact=HEAVY_CONTACT,
        isotropic_friction=ONE_ROBOT_HOLD,
        num_robots=2,
    ),
    # Beyond the paper (module docstring): the heavy pallet's rule for three and four robots
    **{
        label: PalletPhysics(
            f"{num_robots}-robot",
            mass=mass,
            friction=None,
            contact=HEAVY_CONTACT,
            isotropic_friction=TEAM_HOLD[num_robots - 1],
            turning_radius=CORNER_RADIUS,
            num_robots=num_robots,
        )
        for label, num_robots, mass in ((0.6, 3, 240.0), (1.0, 4, 360.0))
    },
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
    names = ", ".join(f"{label} ({physics.name})" for label, physics in PALLETS.items())
    raise ValueError(f"pallet_mass must be one of {names}; got {mass!r}")


def pallet_for(num_robots: int) -> float:
    """The label in ``PALLETS`` of the pallet built for ``num_robots`` (0.1 for one robot, 0.3 for two)."""
    for label, physics in PALLETS.items():
        if physics.num_robots == num_robots:
            return label
    raise ValueError(
        f"num_robots must be one of {sorted(p.num_robots for p in PALLETS.values())}, got {num_robots!r}"
    )


class Pallet(composer.Entity):
    """The object to transport; ``mass``: the paper's mass in kg, 0.1 (light, for one robot) or 0.3
    (heavy, for two: Sec. 7.2-7.3), or beyond the paper 0.6 and 1.0 (three and four robots), simulated
    as ``PALLETS[mass]``; ``floor_friction``: how the floor holds it (``FLOOR_FRICTIONS``, module
    docstring)."""

    def _build(
        self, mass: float = 0.1, floor_friction: str = DEFAULT_FLOOR_FRICTION, name: str = "pallet"
    ) -> None:
        physics = pallet_physics(mass)
        physics.sliding_friction(check_floor_friction(floor_friction))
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
                # sliding twice, turning, rolling twice
                "friction": [mu, mu, mu * physics.turning_radius, 0.0, 0.0],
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
