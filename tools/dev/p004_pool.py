#!/usr/bin/env python3
"""Paper 004's Table 4, Fig. 13 and Fig. 16 pooled over the scenario experiments.

The paper pools its segmentation confusion (Table 4) and its classification accuracy per
class (Fig. 16) over all 45 validation scenarios (Table 3: 18 with one item, 10 with two,
11 with three, 6 with four). Here each item count is one experiment file
(assets/experiments/p004_scenarios_1 ... _4, one arm per scenario); this script reads
their output folders and sums the counts of every arm's runs:

  testbed experiment p004_scenarios_1 --out D1 --threads 2   # ... _2, _3, _4 likewise
  python3 tools/dev/p004_pool.py D1 D2 D3 D4 [--markdown] [--arms]

(--arms: one line per scenario as well). Finished runs only: an experiment still running
contributes the arms it has finished.

Per folder (item count) and pooled: scenarios (arms with a run), TP / FN / FP summed,
accuracy = TP / (TP + FN + FP) (the paper's 87.84 % is the same formula with TN = 0),
the mean of the per-scenario accuracies (Fig. 13's bars), classification accuracy per
class from the summed correct / samples, its mean over the classes present and over the
seven classes of Fig. 16 (the paper removed both rotary table classes, 57 and 58), the
mean cycle time and segments per cycle over the scenarios. Nothing is recomputed from
images: the numbers are the runs' SCORES.json.
"""
import glob
import json
import os
import sys

PAPER = {1: "99.58 %", 2: "94.7 %", 3: "(lower)", 4: "(lowest)", "pooled": "87.84 % (8407 / 1245 / 22)"}
NAMES = {50: "bar", 51: "clamp", 52: "silicone gun", 53: "hammer", 54: "drill", 55: "tongs", 56: "rotary disk",
         57: "rotary table LA", 58: "rotary table full"}
FIG16 = [50, 51, 52, 53, 54, 55, 56]


def runs_of(folder):
    """SCORES.json of every arm's runs under an experiment output folder, by arm id."""
    out = {}
    for path in sorted(glob.glob(os.path.join(folder, "*", "run_*", "SCORES.json"))):
        if not os.path.isfile(os.path.join(os.path.dirname(path), "bench.json")):
            continue  # a run still being written
        arm = os.path.basename(os.path.dirname(os.path.dirname(path)))
        with open(path) as f:
            out.setdefault(arm, []).append(json.load(f))
    return out


def item_count(folder):
    """The item count of p004_scenarios_N (from its runs' bench.json: experiment.json is
    written only when the whole experiment has finished)."""
    for path in sorted(glob.glob(os.path.join(folder, "*", "run_*", "bench.json"))):
        with open(path) as f:
            name = json.load(f).get("experiment", "")
        tail = name.rsplit("_", 1)[-1]
        return int(tail) if tail.isdigit() else name
    return folder


class Pool:
    def __init__(self):
        self.tp = self.fn = self.fp = 0
        self.scenario_acc, self.cycle, self.segments = [], [], []
        self.correct, self.samples = {}, {}

    def add(self, s):
        seg = s["segmentation"]
        self.tp += seg["tp"]
        self.fn += seg["fn"]
        self.fp += seg["fp"]
        self.scenario_acc.append(s["segmentation_accuracy"])
        ds = s.get("detector_stats", {})
        if "cycle_time_4cams_s" in ds:
            self.cycle.append(ds["cycle_time_4cams_s"])
        if "segments_per_cycle" in ds.get("detect", {}):
            self.segments.append(ds["detect"]["segments_per_cycle"])
        for cls, v in s.get("classification", {}).get("per_class", {}).items():
            self.correct[int(cls)] = self.correct.get(int(cls), 0) + v["correct"]
            self.samples[int(cls)] = self.samples.get(int(cls), 0) + v["samples"]

    def merge(self, other):
        for s in ("tp", "fn", "fp"):
            setattr(self, s, getattr(self, s) + getattr(other, s))
        self.scenario_acc += other.scenario_acc
        self.cycle += other.cycle
        self.segments += other.segments
        for c in other.samples:
            self.correct[c] = self.correct.get(c, 0) + other.correct[c]
            self.samples[c] = self.samples.get(c, 0) + other.samples[c]

    def accuracy(self):
        n = self.tp + self.fn + self.fp
        return self.tp / n if n else float("nan")

    def class_acc(self, classes=None):
        cs = [c for c in (classes or sorted(self.samples)) if self.samples.get(c, 0) > 0]
        return sum(self.correct[c] / self.samples[c] for c in cs) / len(cs) if cs else float("nan")


def mean(v):
    return sum(v) / len(v) if v else float("nan")


def pct(x):
    return "%.1f %%" % (100 * x) if x == x else "-"


def main(argv):
    md = "--markdown" in argv
    per_arm = "--arms" in argv
    folders = [a for a in argv if not a.startswith("--")]
    if not folders:
        print(__doc__)
        return 2
    total = Pool()
    rows = []
    for folder in folders:
        p = Pool()
        arms = runs_of(folder)
        for arm_id, arm in arms.items():
            for s in arm:
                p.add(s)
                if per_arm:
                    g = s["segmentation"]
                    print("%s\t%s\tTP %d FN %d FP %d\t%s\tclass. %s" % (
                        os.path.basename(os.path.normpath(folder)), arm_id, g["tp"], g["fn"], g["fp"],
                        pct(s["segmentation_accuracy"]), pct(s.get("classification_accuracy", float("nan")))))
        rows.append((item_count(folder), len(arms), p))
        total.merge(p)
    rows.append(("pooled", sum(r[1] for r in rows), total))
    head = ["items", "scenarios", "paper accuracy", "TP", "FN", "FP", "accuracy", "mean of scenario accuracies",
            "classification, mean over classes (present / Fig. 16's 7)", "cycle, 4 cameras", "segments / cycle"]
    lines = []
    for items, n, p in rows:
        lines.append([str(items), str(n), PAPER.get(items, "-"), str(p.tp), str(p.fn), str(p.fp), pct(p.accuracy()),
                      pct(mean(p.scenario_acc)), "%s / %s" % (pct(p.class_acc()), pct(p.class_acc(FIG16))),
                      "%.0f ms" % (1000 * mean(p.cycle)) if p.cycle else "-",
                      "%.2f" % mean(p.segments) if p.segments else "-"])
    if md:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for l in lines:
            print("| " + " | ".join(l) + " |")
        print()
        print("| class | " + " | ".join(NAMES[c] for c in sorted(total.samples)) + " |")
        print("|" + "---|" * (len(total.samples) + 1))
        print("| pooled accuracy (correct / samples) | " + " | ".join(
            "%s (%d / %d)" % (pct(total.correct[c] / total.samples[c]), total.correct[c], total.samples[c])
            for c in sorted(total.samples)) + " |")
    else:
        for l in [head] + lines:
            print("\t".join(l))
        for c in sorted(total.samples):
            print("%s\t%d / %d\t%s" % (NAMES.get(c, c), total.correct[c], total.samples[c],
                                      pct(total.correct[c] / total.samples[c])))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
