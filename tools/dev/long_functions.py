#!/usr/bin/env python3
"""Rough function-length scanner for C++: top-level brace blocks that look like function bodies."""
import sys, re, os
root = sys.argv[1] if len(sys.argv) > 1 else '.'
minlen = int(sys.argv[2]) if len(sys.argv) > 2 else 100
res = []
for dp, dn, fn in os.walk(root):
    if 'build' in dp or 'third_party' in dp or '/.git' in dp: continue
    for f in fn:
        if not f.endswith(('.cc', '.h')): continue
        p = os.path.join(dp, f)
        txt = open(p, errors='ignore').read()
        # strip comments and strings crudely
        txt2 = re.sub(r'//[^\n]*', '', txt)
        txt2 = re.sub(r'/\*.*?\*/', lambda m: '\n' * m.group(0).count('\n'), txt2, flags=re.S)
        txt2 = re.sub(r'R"([^(]*)\((.*?)\)\1"', lambda m: '""' + '\n' * m.group(0).count('\n'), txt2, flags=re.S)
        txt2 = re.sub(r'"(\\.|[^"\\\n])*"', '""', txt2)
        txt2 = re.sub(r"'(\\.|[^'\\\n])*'", "''", txt2)
        lines = txt2.split('\n')
        depth = 0; start = None; header = ''
        stack = []
        for i, line in enumerate(lines):
            for ch in line:
                if ch == '{':
                    # function body if preceded by ) or const etc. and at namespace/class depth
                    stack.append((i, line))
                elif ch == '}':
                    if stack:
                        si, sl = stack.pop()
                        n = i - si + 1
                        if n >= minlen:
                            # only report outermost-ish that look like functions
                            prev = lines[max(0, si-2):si+1]
                            hdr = ' '.join(x.strip() for x in prev)
                            if re.search(r'\)\s*(const)?\s*(override)?\s*(noexcept)?\s*(->\s*[\w:<>]+)?\s*\{\s*$', hdr) or 'TEST' in hdr:
                                res.append((n, p, si+1, hdr[-120:]))
res.sort(reverse=True)
seen=set()
for n, p, l, h in res:
    print(f"{n:5d} {p}:{l}  {h}")
