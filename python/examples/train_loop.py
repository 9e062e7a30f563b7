#!/usr/bin/env python3
"""The training loop on on-the-fly data: a tiny conv net learns per-pixel foreground (any
object vs table / background) from generated frames for 20 steps. It trains nothing worth
keeping; it shows where testbed's frames enter a PyTorch loop.

    PYTHONPATH=build/python python3 python/examples/train_loop.py --preset tiny_test --steps 20
"""
import argparse
import time

import torch
from torch import nn
from torch.utils.data import DataLoader

from testbed.torch_data import GeneratedFrames, collate


def foreground(targets, shape):
    """B x 1 x H x W float: 1 where any visible mask is set."""
    out = torch.zeros(len(targets), 1, *shape)
    for b, t in enumerate(targets):
        if len(t["masks"]):
            out[b, 0] = t["masks"].amax(dim=0).float()
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--preset", default="tiny_test")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--batch", type=int, default=4)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    torch.manual_seed(0)
    data = GeneratedFrames(a.preset, seed=a.seed, scenes=a.steps * a.batch)
    loader = DataLoader(data, batch_size=a.batch, num_workers=a.workers, collate_fn=collate)
    net = nn.Sequential(nn.Conv2d(4, 16, 3, padding=1), nn.ReLU(), nn.Conv2d(16, 16, 3, padding=1), nn.ReLU(),
                        nn.Conv2d(16, 1, 1))
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    loss_fn = nn.BCEWithLogitsLoss()
    t0 = time.perf_counter()
    for step, (images, targets) in enumerate(loader):
        depth = torch.stack([t["depth"] for t in targets])
        x = torch.cat([images, depth], dim=1)  # RGB-D input
        y = foreground(targets, images.shape[-2:])
        loss = loss_fn(net(x), y)
        opt.zero_grad()
        loss.backward()
        opt.step()
        print(f"step {step:2d} loss {loss.item():.4f} ({images.shape[0]} frames, "
              f"{sum(len(t['labels']) for t in targets)} objects)")
    print(f"{a.steps * a.batch} frames in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
