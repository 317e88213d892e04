"""TurtleBot3 Waffle entity: a planar differential-drive base (Sec. 7.1).

The base moves on the floor plane through three joints (slide x, slide y, hinge yaw). Three velocity
actuators on a site at the wheel axle act in the robot's own frame:
- ``drive`` tracks the commanded forward speed v with a force limit (the wheels' traction),
- ``turn`` tracks the commanded yaw rate w with a torque limit,
- ``lateral`` holds the sideways speed at 0 with a force limit equal to the tyres' friction, so the
  robot does not slide sideways unless pushed harder than its tyres can hold.

Footprint and mass from the ROBOTIS URDF (turtlebot3_waffle.urdf.xacro):
- base_link collision box 0.266 x 0.266 x 0.094 m centred at (-0.064, 0, 0.047) from base_footprint,
  base_footprint 0.010 m above the floor;
- masses: base_link 1.3729096 kg, two wheels 0.028498940 kg each (radius 0.033 m, at y = +-0.144 m),
  two casters 0.005 kg each, base_scan (LDS) 0.114 kg: 1.554 kg in all;
- base_link izz 1.4612727e-02 kg m^2.
"""

from __future__ import annotations

from dm_control import composer, mjcf

from paper_repro import rules
from paper_repro.scene.planar import add_planar_joints

BASE_HEIGHT = 0.010  # base_footprint above the floor (URDF base_joint)
MASS = 1.3729096 + 2 * 0.028498940 + 2 * 0.005 + 0.114  # kg, URDF links (see module docstring)
IZZ = 1.4612727e-02  # kg m^2, URDF base_link
WHEEL_RADIUS = 0.033
WHEEL_Y = 0.144  # half the wheel separation (URDF wheel joints)
GRAVITY = 9.81

# Drive calibration (tests/test_drive.py checks each number named in the docstrings):
TYRE_FRICTION = 1.0  # rubber on concrete: the tyres hold mu * m * g = 15.2 N, forwards and sideways.
DRIVE_FORCE = TYRE_FRICTION * MASS * GRAVITY  # N. Traction-limited: the two XM430 wheel motors could
#   give far more (3 N m stall torque at r = 0.033 m), so the tyres set the push. At the tyre limit the
#   robot's push is as large as it can be against the momentum it carries into a ram (1.55 N s at 1 m/s,
#   the same for any drive), which is what lets a heavy pallet resist one robot by any sequence of actions
#   (scene/pallet.py) while two push it.
DRIVE_GAIN = 100.0  # N per m/s of speed error: 10 ms time constant, and the robot holds 0.98 m/s
#   while pushing the light pallet; the implicitfast integrator keeps it stable at the 0.02 s step.
TURN_TORQUE = DRIVE_FORCE * WHEEL_Y  # N m, 2.19: the drive force split over the wheels at +-0.144 m.
#   Pushing the light pallet forward-left for 3 s turns the robot 0.80 rad (0.9 rad free): it steers.
TURN_GAIN = 6.0  # N m per rad/s of yaw-rate error: steady turning error under 2% at v = +-1 m/s; from 8
#   on, this servo oscillates when reversing and turning at the 0.02 s physics step.
LATERAL_GAIN = 1000.0  # N per m/s of sideways slip: under 12 N it creeps 12 mm/s, i.e. it holds; 2000 is
#   unstable at the 0.02 s physics step when turning.


class Turtlebot(composer.Entity):
    """One TurtleBot3 Waffle. Its pose (x, y, yaw) is base_footprint: the wheel axle centre."""

    def _build(self, name: str = "robot") -> None:
        self._mjcf_root = mjcf.RootElement(model=name)
        base = self._mjcf_root.worldbody.add("body", name="base", pos=[0, 0, BASE_HEIGHT])
        self._joints = add_planar_joints(base)
        base.add("inertial", pos=[rules.ROBOT_BOX_OFFSET, 0, 0.047], mass=MASS, diaginertia=[IZZ, IZZ, IZZ])
        half = [rules.ROBOT_HALF[0], rules.ROBOT_HALF[1], rules.ROBOT_BOX[2] / 2]
        self._chassis = base.add(
            "geom",
            name="chassis",
            type="box",
            size=half,
            pos=[rules.ROBOT_BOX_OFFSET, 0, half[2]],
            rgba=[0.2, 0.2, 0.25, 1],
            mass=0,
        )
        for side, y in (("left", WHEEL_Y), ("right", -WHEEL_Y)):  # visual only
            base.add(
                "geom",
                name=f"wheel_{side}",
                type="cylinder",
                size=[WHEEL_RADIUS, 0.009],
                pos=[0, y, WHEEL_RADIUS - BASE_HEIGHT],
                euler=[90, 0, 0],
                contype=0,
                conaffinity=0,
                rgba=[0.05, 0.05, 0.05, 1],
                mass=0,
            )
        base.add(
            "geom",
            name="lidar",
            type="cylinder",
            size=[0.035, 0.016],
            pos=[rules.ROBOT_BOX_OFFSET, 0, 0.13],
            contype=0,
            conaffinity=0,
            rgba=[0.1, 0.1, 0.1, 1],
            mass=0,
        )
        base.add(  # heading marker, visual only
            "geom",
            name="heading",
            type="box",
            size=[0.02, 0.01, 0.002],
            pos=[0.04, 0, 0.096],
            contype=0,
            conaffinity=0,
            rgba=[0.9, 0.6, 0.1, 1],
            mass=0,
        )
        site = base.add("site", name="axle", pos=[0, 0, 0], size=[0.01])
        actuators = {  # velocity servos in the robot's frame: (gear, gain, force or torque limit)
            "drive": ([1, 0, 0, 0, 0, 0], DRIVE_GAIN, DRIVE_FORCE),
            "turn": ([0, 0, 0, 0, 0, 1], TURN_GAIN, TURN_TORQUE),
            "lateral": ([0, 1, 0, 0, 0, 0], LATERAL_GAIN, TYRE_FRICTION * MASS * GRAVITY),  # ctrl stays 0
        }
        self._actuators = {
            name: self._mjcf_root.actuator.add(
                "velocity",
                name=name,
                site=site,
                gear=gear,
                kv=gain,
                forcelimited=True,
                forcerange=[-limit, limit],
            )
            for name, (gear, gain, limit) in actuators.items()
        }

    @property
    def mjcf_model(self) -> mjcf.RootElement:
        return self._mjcf_root

    @property
    def joints(self) -> tuple:
        """(x, y, yaw) joints of the planar base."""
        return self._joints

    @property
    def drive(self) -> mjcf.Element:
        """Forward-speed actuator (ctrl: v in m/s)."""
        return self._actuators["drive"]

    @property
    def turn(self) -> mjcf.Element:
        """Yaw-rate actuator (ctrl: w in rad/s)."""
        return self._actuators["turn"]

    @property
    def chassis(self) -> mjcf.Element:
        return self._chassis
