#!/usr/bin/env python3
"""Frames/s into a PyTorch DataLoader with 2 workers (GeneratedFrames) against `testbed
generate` to disk then reading the dataset back (BopReader: rgb, depth, visible masks,
ground truth), for the same preset, seed and scenes (python/README.md reports the figures).

    PYTHONPATH=build/python python3 python/examples/loader_speed.py --bin build/bin/testbed \
        --preset tabletop_basic --scenes 20 --seed 1001
"""
import argparse
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader

import testbed
from testbed.torch_data import GeneratedFrames, collate


def loader_fps(preset, seed, scenes, workers):
    data = GeneratedFrames(preset, seed=seed, scenes=scenes, threads=1)
    t0 = time.perf_counter()
    frames = 0
    for images, _ in DataLoader(data, batch_size=1, num_workers=workers, collate_fn=collate):
        frames += images.shape[0]
    return frames / (time.perf_counter() - t0), frames


def disk_fps(binary, preset, seed, scenes):
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "data"
        t0 = time.perf_counter()
        subprocess.run([binary, "generate", "--preset", preset, "--scenes", str(scenes), "--seed", str(seed),
                        "--out", str(out)], check=True, capture_output=True)
        t_gen = time.perf_counter() - t0
        reader = testbed.BopReader(out)
        frames = 0
        for sid in reader.scenes("test"):
            scene = reader.load_scene("test", sid)
            for im in scene.im_ids:
                image = torch.from_numpy(np.ascontiguousarray(reader.rgb(scene, im).transpose(2, 0, 1))).float() / 255
                depth = torch.from_numpy(np.array(reader.depth(scene, im)))
                masks = [reader.mask_visib(scene, im, g["gt_id"]) for g in scene.images[im]["gts"]]
                frames += 1
        total = time.perf_counter() - t0
        return frames / total, frames, t_gen, total - t_gen


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin", default="testbed", help="the testbed executable")
    ap.add_argument("--preset", default="tabletop_basic")
    ap.add_argument("--scenes", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1001)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=1, help="runs of each; the median is reported")
    a = ap.parse_args()
    torch.set_num_threads(1)
    loader, disk = [], []
    for _ in range(a.repeat):
        fps, n = loader_fps(a.preset, a.seed, a.scenes, a.workers)
        loader.append(fps)
        dfps, dn, t_gen, t_read = disk_fps(a.bin, a.preset, a.seed, a.scenes)
        disk.append(dfps)
        print(f"loader {fps:.2f} frames/s ({n} frames, {a.workers} workers); generate+read {dfps:.2f} frames/s "
              f"({dn} frames: generate {t_gen:.1f} s, read {t_read:.1f} s)")
    ratio = statistics.median(loader) / statistics.median(disk)
    print(f"median: loader {statistics.median(loader):.2f} frames/s, generate+read {statistics.median(disk):.2f} "
          f"frames/s, ratio {ratio:.2f}")


if __name__ == "__main__":
    main()
