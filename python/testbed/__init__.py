"""testbed: the simulation testbed for 3D object detection, from Python.

    import testbed
    gen = testbed.Generator("tabletop_basic", seed=7)      # as `testbed generate --seed 7`
    scene = gen.scene(0)                                   # scene 0, equal to its scene.json
    frames = gen.frames(0)                                 # one dict of numpy arrays per camera
    frames[0]["rgb"].shape, frames[0]["depth"].dtype       # (480, 640, 3) uint8, float32 metres

See python/README.md for every function and the measured figures.
"""
import os as _os

try:  # written by `cmake --install` only (python/CMakeLists.txt): where the installed assets are
    from ._installed import ASSETS_RELATIVE as _ASSETS_RELATIVE
except ImportError:  # the build tree: the C++ part uses the checkout's assets/
    _ASSETS_RELATIVE = None
if _ASSETS_RELATIVE and not _os.environ.get("TESTBED_ASSETS"):
    _installed_assets = _os.path.normpath(_os.path.join(_os.path.dirname(__file__), _ASSETS_RELATIVE))
    if _os.path.isdir(_installed_assets):
        _os.environ["TESTBED_ASSETS"] = _installed_assets  # read by the C++ part's AssetsDir()

from ._testbed import (  # noqa: F401,E402  (the C++ part)
    BopReader,
    BopScene,
    BopSceneWriter,
    BopWriter,
    Camera,
    Frame,
    Generator,
    Preset,
    Renderer,
    Scene,
    assets_dir,
    depth_invalid_names,
    load_preset,
    model_info,
    models,
    scene_seed,
    score,
    sensor_presets,
)

__all__ = [
    "BopReader", "BopScene", "BopSceneWriter", "BopWriter", "Camera", "Frame", "Generator",
    "Preset", "Renderer", "Scene", "assets_dir", "depth_invalid_names", "load_preset", "model_info", "models",
    "scene_seed", "score", "sensor_presets",
]
