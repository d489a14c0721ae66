"""A cell's world: one MuJoCo model with several arms, each seen by its controller as a plant.

:class:`CellWorld` compiles the scene with every arm (physics/scene.py ``cell_mjcf``: each
arm's names under its own prefix) into one model and one simulation state, and gives each arm
a :class:`MujocoPlant` that shares them. A tick steps the world once for all the arms
(:func:`mujoco_plant.step_arms`); each plant reads only its own joints, sensors and contacts,
as each real arm's controller does; another arm is, to it, part of the environment: touching
it is a collision. Objects are shared: one arm can hand a cube to the other.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import mujoco

from rtde_emu.physics.mujoco_plant import MujocoPlant, step_arms
from rtde_emu.physics.plant import PhysicsError
from rtde_emu.physics.scene import CellArm, SceneError, cell_mjcf
from rtde_emu.state import TICK_S


class CellWorld:
    """One world, several arms (see the module docstring).

    Raises:
        PhysicsError: the scene or an arm cannot be composed or compiled.
    """

    def __init__(
        self, scene_path: Path | str, arms: Sequence[CellArm], *, tick_s: float = TICK_S
    ) -> None:
        try:
            xml, files = cell_mjcf(scene_path, list(arms))
            model = mujoco.MjModel.from_xml_string(xml, files)
        except (ValueError, SceneError) as exc:
            raise PhysicsError(f"cannot build the cell from {scene_path}: {exc}") from exc
        self.arms = tuple(arms)
        self.model = model
        self.data = mujoco.MjData(model)
        self.plants: tuple[MujocoPlant, ...] = tuple(
            MujocoPlant(
                scene_path,
                tick_s=tick_s,
                arm=a.arm,
                prefix=a.prefix,
                shared=(model, self.data, self.step),
            )
            for a in arms
        )
        # each arm its own contact bit, the world's and the other arms' in its affinity: arms
        # touch the world and each other, not themselves (MujocoPlant.collide_as)
        bits = [1 << (i + 1) for i in range(len(self.plants))]
        for plant, bit in zip(self.plants, bits, strict=True):
            plant.collide_as(bit, 1 | (sum(bits) & ~bit))
        mujoco.mj_forward(model, self.data)

    def plant(self, name: str) -> MujocoPlant:
        for a, p in zip(self.arms, self.plants, strict=True):
            if a.name == name:
                return p
        raise KeyError(name)

    def step(self) -> None:
        """One controller period for the whole world and every arm in it."""
        step_arms(self.plants)
