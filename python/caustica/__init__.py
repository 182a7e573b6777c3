"""Caustica from Python: load pbrt-v3 scenes, render them to NumPy arrays, read, write and
compare images, and merge the shards of a render.

    import caustica
    scene = caustica.load("scene.pbrt")
    image = caustica.render(scene, iterations=64, photons=200_000)      # (H, W, 3) float32
    image, stats = caustica.render("scene.pbrt", integrator="path", spp=16, stats=True)

The renders are the command line's (the same settings code), so an image equals the one
`caustica scene.pbrt --iterations 64 ...` writes, bit for bit. The GIL is released while
rendering; Ctrl-C (KeyboardInterrupt) stops after the current iteration and is re-raised, as
is any exception raised by a `progress` callback.
"""

import json as _json
import os as _os

from . import _caustica
from ._caustica import RenderError, SceneError

__all__ = [
    "Scene",
    "SceneError",
    "RenderError",
    "load",
    "render",
    "resume",
    "merge",
    "read",
    "write",
    "diff",
]

Scene = _caustica.PyScene

_SETTINGS = (
    "integrator",
    "iterations",
    "photons",
    "radius",
    "spp",
    "seed",
    "time_limit",
    "radius_schedule",
    "checkpoint",
    "checkpoint_every",
    "shard",
)


class _Loaded:
    """A scene with the render settings given to `load` as defaults."""

    def __init__(self, scene, overrides):
        self.scene = scene
        self.overrides = overrides

    def info(self):
        return self.scene.info()

    def __repr__(self):
        return repr(self.scene)


def load(path=None, **overrides):
    """Load a pbrt-v3 scene (several files: a list, read in order; None: the demo scene).

    Keyword arguments are render settings (those of `render`) that apply to every render of
    this scene unless `render` is given others. Raises SceneError (with `file`, `line`,
    `column` and `message`) for a bad scene.
    """
    unknown = set(overrides) - set(_SETTINGS) - {"nthreads"}
    if unknown:
        raise TypeError("unknown settings: " + ", ".join(sorted(unknown)))
    if path is None:
        paths = []
    elif isinstance(path, (str, _os.PathLike)):
        paths = [_os.fspath(path)]
    else:
        paths = [_os.fspath(p) for p in path]
    return _Loaded(_caustica.load(paths), overrides)


def render(scene_or_path=None, *, integrator=None, iterations=None, photons=None,
           radius=None, spp=None, nthreads=None, seed=None, time_limit=None,
           radius_schedule=None, checkpoint=None, checkpoint_every=None, shard=None,
           progress=None, stats=False, _resume=None):
    """Render a scene (or a scene file) to a (H, W, 3) float32 linear-RGB array.

    integrator: "sppm", "path" or "volpath" (default: the scene's); iterations, photons (per
    iteration), radius: SPPM; spp: the path tracer's samples per pixel; nthreads: worker
    threads (default: one per core); seed: independent noise (0: the default sequences);
    time_limit: seconds; radius_schedule: "perpixel" or "global"; checkpoint (a path) and
    checkpoint_every: save the state; shard: (K, N). progress(done, total, photons, seconds)
    is called after every SPPM iteration; if it raises, the render stops and the exception
    is re-raised. With stats=True, returns (image, stats dict).
    """
    if isinstance(scene_or_path, _Loaded):
        loaded = scene_or_path
    else:
        loaded = load(scene_or_path)
    given = dict(integrator=integrator, iterations=iterations, photons=photons,
                 radius=radius, spp=spp, seed=seed, time_limit=time_limit,
                 radius_schedule=radius_schedule, checkpoint=checkpoint,
                 checkpoint_every=checkpoint_every, shard=shard)
    settings = {k: v for k, v in loaded.overrides.items() if k in _SETTINGS}
    settings.update({k: v for k, v in given.items() if v is not None})
    if checkpoint is not None:
        settings["checkpoint"] = _os.fspath(checkpoint)
    if nthreads is None:
        nthreads = loaded.overrides.get("nthreads")
    image, stats_json = _caustica.render(loaded.scene, settings, nthreads, progress, _resume)
    if stats:
        return image, _json.loads(stats_json)
    return image


def resume(checkpoint, scene=None, **kwargs):
    """Continue the render saved in `checkpoint` (the scene recorded in it, or `scene`), with
    the settings it was started with (`render`'s keyword arguments, given again, must agree;
    `iterations` may be raised). Saves the state back to `checkpoint`."""
    checkpoint = _os.fspath(checkpoint)
    if scene is None:
        scene = _caustica.checkpoint_scenes(checkpoint) or None
    kwargs.setdefault("checkpoint", checkpoint)
    return render(scene, _resume=checkpoint, **kwargs)


def merge(parts):
    """The image of a complete set of shard checkpoints, bit for bit the single-process one."""
    return _caustica.merge([_os.fspath(p) for p in parts])


def read(path):
    """Read an EXR, PFM or PNG image as a (H, W, 3) float32 linear-RGB array."""
    return _caustica.read(_os.fspath(path))


def write(path, image):
    """Write a (H, W, 3) float32 array as EXR, PFM or PNG (by the extension), atomically."""
    import numpy as np

    _caustica.write(_os.fspath(path), np.ascontiguousarray(image, dtype=np.float32))


def diff(a, b):
    """The statistics `caustica diff` prints, of image A against the reference B (arrays or
    image paths): per-channel means, RMSE, relative MSE, largest difference."""
    import numpy as np

    def arr(x):
        if isinstance(x, (str, _os.PathLike)):
            return read(x)
        return np.ascontiguousarray(x, dtype=np.float32)

    return _caustica.diff(arr(a), arr(b))
