"""On-the-fly training data: generated frames streamed into a PyTorch DataLoader.

    from testbed.torch_data import GeneratedFrames, collate
    data = GeneratedFrames("tabletop_basic", seed=7, scenes=1000)
    loader = torch.utils.data.DataLoader(data, batch_size=4, num_workers=2, collate_fn=collate)
    for images, targets in loader:   # images: B x 3 x H x W float in [0, 1]; targets: list of dicts
        ...

Scene i of the epoch is scene i of `testbed generate --preset P --seed K` (same layout, same
images, same sensor noise). Worker w of n renders the scenes i with i % n == w
(torch.utils.data.get_worker_info()), so every scene is rendered exactly once per epoch and
the epoch's frames do not depend on num_workers; with batch_size 1 or frames_per_scene 1
the DataLoader (which takes from its workers in turn) even yields them in scene order.
`epoch_seed(e)` gives another run seed per epoch when every epoch should see new scenes.

Each worker builds its own testbed.Generator (model BVHs, sensor models) on its first
frame; rendering runs on `threads` TBB threads per worker (1 suits one worker per core).
"""
import numpy as np
import torch
from torch.utils.data import IterableDataset, get_worker_info

import testbed


def to_sample(frame):
    """A frame dict of testbed.Generator.frames as tensors: (image, target).

    image: 3 x H x W float32 RGB in [0, 1]. target: depth (1 x H x W metres, 0 invalid),
    boxes (N x 4 float32 x0, y0, x1, y1 of the visible part, pixels), labels (N obj ids),
    masks (N x H x W uint8 visible masks), cam_from_obj (N x 4 x 4 float32, metres),
    visib_fract (N), K (3 x 3), scene_id, im_id, for the N instances with visible pixels.
    """
    visible = frame["px_counts"][:, 2] > 0
    bbox = frame["bbox_visib"][visible].astype(np.float32)
    boxes = np.concatenate([bbox[:, :2], bbox[:, :2] + bbox[:, 2:]], axis=1) if len(bbox) else np.zeros((0, 4), np.float32)
    masks = [m for m, v in zip(frame["masks_visib"], visible) if v]
    h, w = frame["depth"].shape
    image = torch.from_numpy(np.ascontiguousarray(frame["rgb"].transpose(2, 0, 1))).float().div_(255.0)
    target = {
        "depth": torch.from_numpy(np.array(frame["depth"]))[None],
        "boxes": torch.from_numpy(boxes),
        "labels": torch.from_numpy(frame["obj_ids"][visible].astype(np.int64)),
        "masks": torch.from_numpy(np.stack(masks) // 255 if masks else np.zeros((0, h, w), np.uint8)),
        "cam_from_obj": torch.from_numpy(frame["cam_from_obj"][visible].astype(np.float32)),
        "visib_fract": torch.from_numpy(frame["visib_fract"][visible].astype(np.float32)),
        "K": torch.from_numpy(frame["K"].astype(np.float32)),
        "scene_id": frame["scene_id"],
        "im_id": frame["im_id"],
    }
    return image, target


def collate(batch):
    """Stacks the images (same size within a preset); targets stay a list (N varies)."""
    images, targets = zip(*batch)
    return torch.stack(images), list(targets)


def epoch_seed(run_seed, epoch):
    """A run seed for epoch `epoch` of a run (new scenes every epoch, reproducibly)."""
    return testbed.scene_seed(run_seed, 1_000_000_000 + epoch)


class GeneratedFrames(IterableDataset):
    """Frames of scenes 0 .. scenes-1 of (preset, seed, sensor), rendered in the workers.

    transform(frame_dict) -> sample; default to_sample. normals / object_coords add those
    layers to the frame dict (they cost render time)."""

    def __init__(self, preset, seed=0, scenes=100, sensor="", threads=1, transform=to_sample,
                 normals=False, object_coords=False):
        super().__init__()
        if scenes < 0:
            raise ValueError(f"scenes: must be >= 0, got {scenes}")
        testbed.load_preset(preset)  # a bad name fails here, not in a worker
        self.preset, self.seed, self.scenes, self.sensor = preset, seed, scenes, sensor
        self.threads, self.transform = threads, transform
        self.normals, self.object_coords = normals, object_coords

    def shard(self):
        """The scene indices of the calling worker (all of them outside a DataLoader worker)."""
        info = get_worker_info()
        worker, workers = (info.id, info.num_workers) if info is not None else (0, 1)
        return range(worker, self.scenes, workers)

    def __iter__(self):
        gen = testbed.Generator(self.preset, seed=self.seed, sensor=self.sensor, threads=self.threads)
        for i in self.shard():
            for frame in gen.frames(i, normals=self.normals, object_coords=self.object_coords):
                yield self.transform(frame) if self.transform else frame
