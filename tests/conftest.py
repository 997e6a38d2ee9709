"""Test-session defaults that `make test` exports too, so a bare `pytest` in the venv runs the same suite."""

import os

# MuJoCo picks its GL backend at import; GLFW (its default) needs a display, which CI and servers lack.
os.environ.setdefault("MUJOCO_GL", "egl")
