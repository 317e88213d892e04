"""Warehouse arena: floor, four walls around x in [-1.5, 6.0], y in [-3.0, 3.0] m, and the goal (Sec. 7.1)."""

from __future__ import annotations

from dm_control import composer, mjcf

from paper_repro import rules

WALL_THICKNESS = 0.1
WALL_HEIGHT = 0.5
WALL_SOLMIX = 1e6  # walls keep MuJoCo's stiff default contact against everything, the soft pallet included
PHYSICS_TIMESTEP = 0.02  # s: the largest step at which the drive servos stay stable (docs/modelling.md)


class Warehouse(composer.Arena):
    """Floor, walls (their inner faces on the arena bounds) and a non-colliding goal marker."""

    def _build(self, name: str = "warehouse") -> None:
        super()._build(name=name)
        root = self._mjcf_root
        root.option.timestep = PHYSICS_TIMESTEP
        root.option.integrator = "implicitfast"
        # No warm start: every step solves from scratch, so a state alone fixes the next state and the
        # batched simulator (mujoco.rollout) reproduces the composer environment exactly.
        root.option.flag.warmstart = "disable"
        root.asset.add(
            "texture",
            name="grid",
            type="2d",
            builtin="checker",
            width=300,
            height=300,
            rgb1=[0.55, 0.55, 0.55],
            rgb2=[0.6, 0.6, 0.6],
        )
        root.asset.add("material", name="grid", texture="grid", texrepeat=[1, 1], texuniform=True)
        (x0, x1), (y0, y1) = rules.ARENA_X, rules.ARENA_Y
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        self._floor = root.worldbody.add(  # bodies move on planar joints: the floor touches nothing ...
            "geom",
            name="floor",
            type="plane",
            size=[(x1 - x0) / 2 + 0.5, (y1 - y0) / 2 + 0.5, 0.1],
            pos=[cx, cy, 0],
            material="grid",
            contype=0,
            conaffinity=0,
        )
        t, h = WALL_THICKNESS / 2, WALL_HEIGHT / 2
        half_x, half_y = (x1 - x0) / 2 + 2 * t, (y1 - y0) / 2
        walls = {
            "east": ([x1 + t, cy, h], [t, half_y, h]),
            "west": ([x0 - t, cy, h], [t, half_y, h]),
            "north": ([cx, y1 + t, h], [half_x, t, h]),
            "south": ([cx, y0 - t, h], [half_x, t, h]),
        }
        self._walls = [
            root.worldbody.add(
                "geom",
                name=f"wall_{side}",
                type="box",
                pos=pos,
                size=size,
                rgba=[0.35, 0.35, 0.4, 1],
                solmix=WALL_SOLMIX,
            )
            for side, (pos, size) in walls.items()
        ]
        self._goal = root.worldbody.add(
            "geom",
            name="goal",
            type="cylinder",
            size=[rules.D_SUCCESS, 0.002],
            pos=[rules.GOAL[0], rules.GOAL[1], 0.002],
            contype=0,
            conaffinity=0,
            rgba=[0.1, 0.8, 0.2, 0.5],
        )
        root.worldbody.add("camera", name="top", pos=[cx, cy, 9.0], quat=[1, 0, 0, 0])

    @property
    def walls(self) -> list:
        return self._walls

    def hold_on_floor(self, geom: mjcf.Element, friction: list[float]) -> None:
        """... but ``geom`` (the isotropic pallet's foot, ``scene/pallet.py``): one contact pair of the two,
        sliding and turning friction ``friction`` (MuJoCo's five numbers) in an elliptic cone, Coulomb's
        circle (``cone`` is the whole model's: every other contact too), with MuJoCo's default softness
        (a stiffer time constant than 2 physics steps, 0.04 s, is raised to it)."""
        self._mjcf_root.option.cone = "elliptic"
        self._mjcf_root.contact.add("pair", geom1=self._floor, geom2=geom, condim=4, friction=friction)
