"""testbed: the simulation testbed for 3D object detection, from Python.

    import testbed
    gen = testbed.Generator("tabletop_basic", seed=7)      # as `testbed generate --seed 7`
    scene = gen.scene(0)                                   # scene 0, equal to its scene.json
    frames = gen.frames(0)                                 # one dict of numpy arrays per camera
    frames[0]["rgb"].shape, frames[0]["depth"].dtype       # (480, 640, 3) uint8, float32 metres

See python/README.md for every function and the measured figures.
"""
from ._testbed import (  # noqa: F401  (the C++ part)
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
    "Preset", "Renderer", "Scene", "depth_invalid_names", "load_preset", "model_info", "models",
    "scene_seed", "score", "sensor_presets",
]
