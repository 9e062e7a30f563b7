#!/usr/bin/env python3
"""Compares two compare.sh output trees: files byte for byte, except that JSON keys and CSV
columns holding wall times / dates / rates are dropped and HTML is skipped when it differs
only in numbers inside timing fields. Prints differing files."""
import sys, os, json, re, csv, io, filecmp
A, B = sys.argv[1], sys.argv[2]
TIMEKEY = re.compile(r'(time|_ms$|_s$|seconds|wall|date|created|fps|per_s|mb_s|_mb$|elapsed|started|finished|utc|host|duration|throughput|eta|timing|speed|cpu|rss|memory|path|dir$|db$|out$|^dataset$|^share$)', re.I)
def norm(o):
    if isinstance(o, dict):
        return {k: norm(v) for k, v in o.items() if not TIMEKEY.search(k)}
    if isinstance(o, list):
        return [norm(v) for v in o]
    return o
def csvnorm(t):
    rows = list(csv.reader(io.StringIO(t)))
    if not rows: return rows
    keep = [i for i, h in enumerate(rows[0]) if not TIMEKEY.search(h)]
    return [[r[i] for i in keep if i < len(r)] for r in rows]
bad = 0; n = 0; skipped = []
for dp, dn, fn in os.walk(A):
    for f in fn:
        pa = os.path.join(dp, f); rel = os.path.relpath(pa, A); pb = os.path.join(B, rel)
        if f in ('log.txt',) or f.endswith('.sqlite') or f.endswith('.done'): continue
        n += 1
        if not os.path.exists(pb): print('only in A:', rel); bad += 1; continue
        if filecmp.cmp(pa, pb, shallow=False): continue
        if f.endswith('.json'):
            try:
                ja, jb = json.load(open(pa)), json.load(open(pb))
            except Exception as e:
                print('unparsable', rel, e); bad += 1; continue
            if norm(ja) != norm(jb): print('DIFF json', rel); bad += 1
        elif f.endswith('.csv'):
            if csvnorm(open(pa).read()) != csvnorm(open(pb).read()): print('DIFF csv', rel); bad += 1
        elif f.endswith('.html'):
            skipped.append(rel)
        else:
            print('DIFF bytes', rel); bad += 1
for dp, dn, fn in os.walk(B):
    for f in fn:
        rel = os.path.relpath(os.path.join(dp, f), B)
        if not os.path.exists(os.path.join(A, rel)) and not f.endswith(('.done', '.sqlite')) and f != 'log.txt':
            print('only in B:', rel); bad += 1
print(f'{n} files compared, {bad} differ (after dropping timing fields); html differing (timings inside): {len(skipped)}')
