#!/usr/bin/env python3
"""Paper 000's Fig. 7 per object: detection rate vs FPPI for each object of a bench run.

usage: fppi_per_object.py RUN_DIR [FPPI ...]   (RUN_DIR holds results.json and dataset/)

Per object: that object's 2D boxes ranked by score, each matched greedily (in score order)
to an unmatched target GT of the same object in its image with IoU >= 0.5 against the GT's
bbox_visib (PASCAL, as eval's detection_rate); boxes that match nothing are false
positives; FPPI = false positives / images of the split. Targets are the dataset's
test_targets_bop19.json instances. Prints the detection rate reached at each FPPI bound
(default 0.5 1 2 3) and with every box kept.
"""
import glob
import json
import os
import sys


def iou(a, b):
    x0, y0 = max(a[0], b[0]), max(a[1], b[1])
    x1, y1 = min(a[0] + a[2], b[0] + b[2]), min(a[1] + a[3], b[1] + b[3])
    inter = max(0, x1 - x0) * max(0, y1 - y0)
    union = a[2] * a[3] + b[2] * b[3] - inter
    return inter / union if union > 0 else 0


def main():
    run = sys.argv[1]
    bounds = [float(x) for x in sys.argv[2:]] or [0.5, 1, 2, 3]
    targets = json.load(open(os.path.join(run, 'dataset', 'test_targets_bop19.json')))
    want = {(t['scene_id'], t['im_id'], t['obj_id']) for t in targets}
    gts, images = {}, set()  # (scene, im, obj) -> [bbox_visib]
    for d in sorted(glob.glob(os.path.join(run, 'dataset', 'test', '*'))):
        sid = int(os.path.basename(d))
        gt = json.load(open(os.path.join(d, 'scene_gt.json')))
        info = json.load(open(os.path.join(d, 'scene_gt_info.json')))
        for im, lst in gt.items():
            images.add((sid, int(im)))
            for g, i in zip(lst, info[im]):
                key = (sid, int(im), g['obj_id'])
                if key in want and i['visib_fract'] > 0:
                    gts.setdefault(key, []).append(i['bbox_visib'])
    results = json.load(open(os.path.join(run, 'results.json')))
    objs = sorted({k[2] for k in gts} | {r['category_id'] for r in results})
    print('obj  GTs  ' + '  '.join('DR@FPPI<=%g' % b for b in bounds) + '  DR(all)  FPPI(all)')
    for obj in objs:
        boxes = sorted((r for r in results if r['category_id'] == obj), key=lambda r: -r['score'])
        n_gt = sum(len(v) for k, v in gts.items() if k[2] == obj)
        used, tp, fp, curve = set(), 0, 0, []
        for r in boxes:
            key = (r['scene_id'], r['image_id'], obj)
            best, bi = 0.5, -1
            for j, g in enumerate(gts.get(key, [])):
                v = iou(r['bbox'], g)
                if (key, j) not in used and v >= best:
                    best, bi = v, j
            if bi >= 0:
                used.add((key, bi))
                tp += 1
            else:
                fp += 1
            curve.append((fp / len(images), tp / max(n_gt, 1)))
        at = [max([dr for f, dr in curve if f <= b] or [0]) for b in bounds]
        last = curve[-1] if curve else (0, 0)
        print('%3d  %3d  ' % (obj, n_gt) + '  '.join('%10.1f %%' % (100 * a) for a in at) +
              '  %6.1f %%  %8.2f' % (100 * last[1], last[0]))


if __name__ == '__main__':
    main()
