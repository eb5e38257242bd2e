"""Which OpenGL backend off-screen rendering uses: EGL first, then OSMesa, or one clear error.

MuJoCo picks its GL context from the MUJOCO_GL environment variable when `mujoco` is
imported, so `choose_backend()` must run before anything imports mujoco (this module does
not). Each candidate is tried in a subprocess (a broken GL library can abort a process,
and a backend cannot be swapped once mujoco is imported): it builds a tiny model and
renders one frame. A MUJOCO_GL the user set is tried alone and never overridden.
"""

from __future__ import annotations

import os
import subprocess
import sys

BACKENDS = ("egl", "osmesa")  # off-screen only; glfw needs a display and is for the viewer
PROBE_TIMEOUT_S = 60.0

_PROBE = """
import mujoco
model = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size="1"/></worldbody></mujoco>')
renderer = mujoco.Renderer(model, 8, 8)
data = mujoco.MjData(model)
mujoco.mj_forward(model, data)
renderer.update_scene(data)
renderer.render()
renderer.close()
print("ok")
"""

HINTS = {
    "egl": "EGL: Mesa's libEGL (Debian: libegl1 libgl1-mesa-dri) or a GPU driver's",
    "osmesa": "OSMesa: Debian libosmesa6",
}


class RenderBackendError(RuntimeError):
    """No off-screen OpenGL backend works here."""


def probe(backend: str, python: str = sys.executable) -> tuple[bool, str]:
    """(works, why not) for one MUJOCO_GL value, tried in a fresh Python process."""
    env = {**os.environ, "MUJOCO_GL": backend}
    if backend == "osmesa":
        env.setdefault("PYOPENGL_PLATFORM", "osmesa")
    elif backend == "egl":
        env.setdefault("PYOPENGL_PLATFORM", "egl")
    try:
        done = subprocess.run([python, "-c", _PROBE], env=env, capture_output=True, text=True,
                              timeout=PROBE_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return False, f"timed out after {PROBE_TIMEOUT_S:g} s"
    if done.returncode == 0 and done.stdout.strip().endswith("ok"):
        return True, ""
    lines = [line for line in (done.stderr or done.stdout).strip().splitlines() if line.strip()]
    return False, lines[-1] if lines else f"exit status {done.returncode}"


def choose_backend(candidates: tuple[str, ...] = BACKENDS) -> str:
    """Set MUJOCO_GL (and PYOPENGL_PLATFORM) to the first backend that renders; return it.

    A MUJOCO_GL already set is the only one tried. Raises RenderBackendError naming every
    backend tried and why it failed.
    """
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    tried = (chosen,) if chosen else candidates
    failures = []
    for backend in tried:
        ok, why = probe(backend)
        if ok:
            os.environ["MUJOCO_GL"] = backend
            if backend in ("egl", "osmesa"):
                os.environ.setdefault("PYOPENGL_PLATFORM", backend)
            return backend
        failures.append(f"  MUJOCO_GL={backend}: {why}" + (f" (needs {HINTS[backend]})" if backend in HINTS
                                                           else ""))
    where = "the MUJOCO_GL you set does not work" if chosen else "no off-screen OpenGL backend works"
    raise RenderBackendError(f"cannot render: {where}:\n" + "\n".join(failures))
