#!/usr/bin/env python3
# Usage (a short B2 run against the bench images, then one trace per robot):
#   tacit run b2-short.toml --link qemu --no-plots --icount-shift 10 \
#       --images boards/mps2-an386/target/bench/thumbv7em-none-eabihf/release --qemu tools/qemu-profile/qemu-trace.sh
#   tools/qemu-profile/profile.py trace-<pid>.log boards/mps2-an386/target/bench/thumbv7em-none-eabihf/release/arm-leader
"""Per-function instruction counts of the controller's step from a QEMU `-d exec,nochain,in_asm` trace.

A step is everything executed from entering `Timed<..>::step` until the caller (run_lockstep) runs
again. Each executed translation block contributes one count to each of its guest instructions;
instructions are attributed to their source function through DWARF inline chains (addr2line -i).
"""
import collections, re, subprocess, sys

trace, elf = sys.argv[1], sys.argv[2]
depth = int(sys.argv[3]) if len(sys.argv) > 3 else 0
tb_instrs = {}          # host tc.ptr -> [guest pcs]
pending = None          # the last IN: block's pcs
counts = collections.Counter()
steps = 0
inside = False
tre = re.compile(r"^Trace \d+: (0x[0-9a-f]+) \[[0-9a-f]+/([0-9a-f]+)/[0-9a-f]+/[0-9a-f]+\] (.*)$")
with open(trace, errors="replace") as f:
    for line in f:
        if line.startswith("IN:"):
            pending = []
            continue
        if pending is not None and line.startswith("0x"):
            pending.append(int(line.split(":")[0], 16))
            continue
        m = tre.match(line)
        if not m:
            continue
        ptr, pc, sym = m.group(1), int(m.group(2), 16), m.group(3)
        if pending is not None and pending and pending[0] == pc:
            tb_instrs[ptr] = pending
        pending = None
        if "5Timed" in sym and "4step" in sym:
            if not inside:
                steps += 1
            inside = True
        elif "run_lockstep" in sym or sym.startswith("_RNv") and "12run_lockstep" in sym:
            inside = False
        if inside:
            for a in tb_instrs.get(ptr, [pc]):
                counts[a] += 1
addrs = sorted(counts)
out = subprocess.run(["llvm-addr2line", "-f", "-i", "-C", "-e", elf, "--addresses"],
                     input="\n".join(hex(a) for a in addrs), capture_output=True, text=True).stdout
chains = {}
cur = None
lines = out.splitlines()
i = 0
while i < len(lines):
    l = lines[i]
    if l.startswith("0x"):
        cur = int(l, 16); chains[cur] = []; i += 1; continue
    fn = l; loc = lines[i + 1] if i + 1 < len(lines) else ""
    chains[cur].append((fn, loc)); i += 2
total = sum(counts.values())
print(f"steps {steps}, instructions per step {total / max(steps,1):.0f}")
inner = collections.Counter(); incl = collections.Counter(); lines_c = collections.Counter()
def short(fn):
    fn = re.sub(r"<[^<>]*>", "", fn)
    fn = re.sub(r"<[^<>]*>", "", fn)
    fn = re.sub(r"<[^<>]*>", "", fn)
    parts = [p for p in fn.split("::") if p]
    return "::".join(parts[-2:])[:110]
for a, c in counts.items():
    ch = chains.get(a, [("?", "?")])
    inner[short(ch[0][0])] += c
    lines_c[ch[0][1].split("/")[-1]] += c
    for fn in set(short(x[0]) for x in ch):
        incl[fn] += c
print("\n-- innermost function (self) per step --")
for fn, c in inner.most_common(45):
    print(f"{c/steps:8.0f}  {fn}")
print("\n-- inclusive (any frame of the inline chain) per step --")
for fn, c in incl.most_common(60):
    print(f"{c/steps:8.0f}  {fn}")
print("\n-- source line (innermost) per step --")
for fn, c in lines_c.most_common(40):
    print(f"{c/steps:8.0f}  {fn}")
