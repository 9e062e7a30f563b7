#!/usr/bin/env python3
"""A 640 x 480 RGB-D frame with every ground-truth layer (ids, masks, normals, object
coordinates, invalid-depth reasons, poses, visib_fract) into numpy, against the same
Capture timed inside C++ (Renderer.time_capture_ms), interleaved; median of 5 each, per sensor model.

    PYTHONPATH=build/python python3 python/examples/frame_speed.py --seed 1001
"""
import argparse
import statistics
import time

import testbed


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--preset", default="tabletop_basic")
    ap.add_argument("--seed", type=int, default=1001)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--sensors", default="ideal,kinect_v1,azure_kinect_nfov")
    a = ap.parse_args()
    scene = testbed.Generator(a.preset, seed=a.seed).scene(0)
    r = testbed.Renderer(a.preset)
    r.set_scene(scene)
    cam = scene.cameras[0]
    for sensor in a.sensors.split(","):
        r.capture(cam, sensor=sensor)  # warm up (BVHs, sensor model)
        py_ms, cpp_ms = [], []
        for _ in range(a.repeat):  # interleaved, so a change of the machine's load hits both
            t0 = time.perf_counter()
            f = r.capture(cam, sensor=sensor)
            py_ms.append((time.perf_counter() - t0) * 1000)
            cpp_ms += r.time_capture_ms(cam, sensor=sensor, repeat=1)
        h, w = f["depth"].shape
        print(f"{sensor:18s} {w}x{h}: python {statistics.median(py_ms):7.1f} ms, C++ {statistics.median(cpp_ms):7.1f} ms, "
              f"ratio {statistics.median(py_ms) / statistics.median(cpp_ms):.3f}")


if __name__ == "__main__":
    main()
