import os

# Headless rendering; CI installs the EGL libraries (see .ci/run).
os.environ.setdefault("MUJOCO_GL", "egl")
