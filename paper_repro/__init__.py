"""Cooperative object transportation using curriculum-based deep RL: a reproduction in MuJoCo."""

import os

# The scene is never rendered through OpenGL (recordings are drawn with rerun), so dm_control need not
# probe for a display; a user who wants its renderer sets MUJOCO_GL to glfw, egl or osmesa.
os.environ.setdefault("MUJOCO_GL", "disable")


def __getattr__(name: str):
    """``paper_repro.load_policy(path)``: the greedy policy of a trained run (see ``learn/policy.py``);
    imported on first use so that ``import paper_repro`` stays light."""
    if name == "load_policy":
        from paper_repro.learn.policy import load_policy

        return load_policy
    raise AttributeError(f"module 'paper_repro' has no attribute {name!r}")
