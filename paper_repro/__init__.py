"""Cooperative object transportation using curriculum-based deep RL: a reproduction in MuJoCo."""

import os

# The scene is never rendered through OpenGL (recordings are drawn with rerun), so dm_control need not
# probe for a display; a user who wants its renderer sets MUJOCO_GL to glfw, egl or osmesa.
os.environ.setdefault("MUJOCO_GL", "disable")
