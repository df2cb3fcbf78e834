#!/usr/bin/env python3
"""Instructions per function of the firmware on QEMU, from its translation-block trace.

Reads QEMU's `-d in_asm,exec,nochain` log on stdin (scripts/firmware_profile.sh pipes it
through a FIFO: the log of one run is several GB), counts every instruction each executed
block holds, and prints the functions of the ELF by instructions executed; then the call
sites of the library's memory copies and clears (`__aeabi_memcpy*`, `memclr*`, `memmove`),
each with the source line (innermost frame of the runtime or the firmware) that made it.
With --lines, also the source lines by instructions executed (each instruction counted at
the innermost inlined frame of the runtime or the firmware).

Usage: firmware_profile.py ELF [TOP] [--lines]
"""
import bisect
import collections
import re
import subprocess
import sys

elf = sys.argv[1]
top = int(sys.argv[2]) if len(sys.argv) > 2 else 25
lines = "--lines" in sys.argv[3:]

# Function ranges of the ELF (Thumb addresses with the low bit cleared).
symbols = []
nm = subprocess.run(["arm-none-eabi-nm", "-C", "-S", "--defined-only", elf],
                    capture_output=True, text=True, check=True).stdout
for line in nm.splitlines():
    f = line.split(None, 3)
    if len(f) == 4 and f[2] in "tTwW":
        symbols.append((int(f[0], 16) & ~1, int(f[1], 16), f[3]))
symbols.sort()
starts = [s[0] for s in symbols]


def function(addr):
    i = bisect.bisect_right(starts, addr) - 1
    if i >= 0 and addr < symbols[i][0] + symbols[i][1]:
        return symbols[i][2]
    return "?"


def is_copy(name):
    return ("compiler_builtins" in name or "aeabi" in name) and "mem" in name


blocks = {}                          # block start -> its instruction addresses
executed = collections.Counter()     # block start -> executions
copy_sites = collections.Counter()   # (calling block, copy block) -> executions
copy_cache = {}
last_caller = 0
current = None
insn = re.compile(r"^0x([0-9a-f]+):")
for line in sys.stdin:
    if line.startswith("Trace"):
        pc = int(line.split("[")[1].split("/")[1], 16)
        executed[pc] += 1
        current = None
        copying = copy_cache.get(pc)
        if copying is None:
            copying = copy_cache[pc] = is_copy(function(pc))
        if copying:
            copy_sites[(last_caller, pc)] += 1
        else:
            last_caller = pc
    elif line.startswith("IN:"):
        current = None
    else:
        m = insn.match(line)
        if m:
            a = int(m.group(1), 16)
            if current is None:
                current = a
                blocks[a] = []
            blocks[current].append(a)
        elif not line.strip():
            current = None

per_function = collections.Counter()
total = 0
for pc, n in executed.items():
    for a in blocks.get(pc, [pc]):
        per_function[function(a)] += n
    total += n * len(blocks.get(pc, [pc]))
print(f"instructions executed: {total}")
for name, n in per_function.most_common(top):
    print(f"{n:12d} {100 * n / total:5.1f} %  {name}")

by_site = collections.Counter()
for (site, pc), n in copy_sites.items():
    by_site[site] += n * len(blocks.get(pc, [pc]))
copies = sum(by_site.values())
print(f"\nmemory copies and clears: {copies} instructions ({100 * copies / max(total, 1):.1f} %), by call site")
sites = [s for s, _ in by_site.most_common(top)]
# The call in the calling block, and its source line.
dis = subprocess.run(["arm-none-eabi-objdump", "-d", elf], capture_output=True, text=True,
                     check=True).stdout.splitlines()
index = {}
for i, line in enumerate(dis):
    m = re.match(r"^\s+([0-9a-f]+):", line)
    if m:
        index[int(m.group(1), 16)] = i
call = re.compile(r"\sb(l|\.w)?\s+[0-9a-f]+ <(__aeabi_mem|_RNv\w*compiler_builtins3mem)")
for site in sites:
    where = "?"
    i = index.get(site)
    for j in range(i, min(i + 80, len(dis))) if i is not None else []:
        if call.search(dis[j]):
            addr = dis[j].split(":")[0].strip()
            frames = subprocess.run(["arm-none-eabi-addr2line", "-i", "-e", elf, addr],
                                    capture_output=True, text=True).stdout.splitlines()
            ours = [f.split("/src/", 1)[-1] for f in frames
                    if "/runtime/src/" in f or "/firmware/src/" in f]
            where = ours[0] if ours else (frames[0] if frames else "?")
            break
    print(f"{by_site[site]:12d} {100 * by_site[site] / total:5.1f} %  {where}  ({function(site)})")

if lines:
    per_insn = collections.Counter()
    for pc, n in executed.items():
        for a in blocks.get(pc, [pc]):
            per_insn[a] += n
    addrs = sorted(per_insn)
    out = subprocess.run(["arm-none-eabi-addr2line", "-a", "-i", "-e", elf]
                         + [hex(a) for a in addrs], capture_output=True, text=True).stdout
    frames = collections.defaultdict(list)
    at = None
    for line in out.splitlines():
        if line.startswith("0x"):
            at = int(line, 16)
        else:
            frames[at].append(line)
    per_line = collections.Counter()
    for a, n in per_insn.items():
        fr = frames.get(a, [])
        ours = [f.split("/src/", 1)[-1] for f in fr
                if "/runtime/src/" in f or "/firmware/src/" in f]
        where = ours[0] if ours else (fr[0] if fr else "?")
        per_line[re.sub(r" \(discriminator \d+\)", "", where)] += n
    print("\nsource lines by instructions executed")
    for where, n in per_line.most_common(top):
        print(f"{n:12d} {100 * n / total:5.1f} %  {where}")
