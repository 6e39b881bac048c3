"""The only package that imports pybullet (in world.py: the world, the Panda, the camera);
the rollout loop and the candidate check run on a SimWorld or on the simulator-free arm, so
importing them loads no pybullet."""

import contextlib
import ctypes
import os

_LIBC = ctypes.CDLL(None)


@contextlib.contextmanager
def quiet_c_output():
    """Silence C-level writes to stdout and stderr (PyBullet prints its build time on import
    and argv[0] on connect); Python exceptions raised inside still propagate normally."""
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:  # no standard streams to silence
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            os.dup2(null.fileno(), 2)
            yield
    finally:
        _LIBC.fflush(None)  # C stdio buffers what it printed: drop it while still silenced
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in saved:
            os.close(fd)
