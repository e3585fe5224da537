"""The ``rapidbaxter`` command line: the application and its commands, one module each
for running the robot (:mod:`.runs`), calibrating it (:mod:`.calibrate`), campaigns (:mod:`.campaign`) and benchmarks
(:mod:`.bench`)."""

import os

# MuJoCo picks its OpenGL backend at import: default to EGL (headless) unless the user chose.
os.environ.setdefault("MUJOCO_GL", "egl")

# The commands are listed in the order their modules register them.
# isort: off
from rapidbaxter.cli import runs, calibrate, campaign, bench

# isort: on
from rapidbaxter.cli._app import app as app
from rapidbaxter.cli._app import main as main

__all__ = ["app", "bench", "calibrate", "campaign", "main", "runs"]
