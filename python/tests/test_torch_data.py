"""Tests of testbed.torch_data (run by ctest as python.torch_data; skipped with a message when
Debian's python3-torch is not installed)."""
import numpy as np
import pytest

torch = pytest.importorskip("torch", reason="python3-torch not installed: the on-the-fly data tests are skipped")
from torch.utils.data import DataLoader  # noqa: E402

import testbed  # noqa: E402
from testbed.torch_data import GeneratedFrames, collate, epoch_seed  # noqa: E402


def epoch(data, workers, batch_size=1):
    out = []
    for images, targets in DataLoader(data, batch_size=batch_size, num_workers=workers, collate_fn=collate):
        for img, t in zip(images, targets):
            out.append((t["scene_id"], t["im_id"], float(img.double().sum()), float(t["depth"].double().sum())))
    return out


@pytest.mark.filterwarnings("ignore:This DataLoader will create")
def test_epoch_is_reproducible_for_any_worker_count_and_no_frame_repeats():
    data = GeneratedFrames("tiny_test", seed=21, scenes=7)
    one = epoch(data, 0)
    assert [k[:2] for k in one] == [(i, 0) for i in range(7)]  # every scene once, in order
    assert len({k[2] for k in one}) == 7  # seven different images
    two = epoch(data, 2)
    three = epoch(data, 3, batch_size=2)
    assert two == one
    assert sorted(three) == sorted(one)
    assert epoch(GeneratedFrames("tiny_test", seed=21, scenes=7), 2) == one
    other = epoch(GeneratedFrames("tiny_test", seed=epoch_seed(21, 1), scenes=7), 0)
    assert {k[2] for k in other}.isdisjoint({k[2] for k in one})


def test_samples_match_the_generator_frames():
    data = GeneratedFrames("tiny_test", seed=8, scenes=2)
    images, targets = next(iter(DataLoader(data, batch_size=2, num_workers=0, collate_fn=collate)))
    assert images.shape == (2, 3, 48, 64) and images.dtype == torch.float32
    assert 0 <= float(images.min()) and float(images.max()) <= 1
    frame = testbed.Generator("tiny_test", seed=8).frames(1)[0]
    t = targets[1]
    np.testing.assert_array_equal(t["depth"][0].numpy(), frame["depth"])
    np.testing.assert_array_equal((images[1].permute(1, 2, 0) * 255).round().byte().numpy(), frame["rgb"])
    visible = frame["px_counts"][:, 2] > 0
    assert t["labels"].tolist() == frame["obj_ids"][visible].tolist()
    assert t["masks"].shape == (int(visible.sum()), 48, 64)
    x0, y0, x1, y1 = t["boxes"][0].tolist()
    ys, xs = np.nonzero(t["masks"][0].numpy())
    assert (x0, y0) == (xs.min(), ys.min()) and (x1, y1) == (xs.max(), ys.max())


def test_bad_preset_fails_in_the_main_process():
    with pytest.raises(RuntimeError, match="unknown scene preset"):
        GeneratedFrames("no_such_preset")
