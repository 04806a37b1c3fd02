#!/usr/bin/env python3
"""How often one thread works alone: the timeline of a multi-threaded run, from `perf`.

    perf record -F 1000 -o run.data target/release/firefront train --threads 2 ...
    perf script -i run.data -F tid,time,ip,sym | scripts/thread-timeline.py MAIN_TID [BIN_MS]

Puts each thread's samples in bins of BIN_MS milliseconds (default 1, one sample per thread at
1 kHz), a sample in the scheduler, a system call or rayon's idle loop counting as idle, and
prints the share of bins in which two or more threads worked, one, or none, and what ran in the
bins where one thread worked alone (MAIN_TID, the process's first thread, is "caller"; the
others "pool"). Bins are short: a thread's sample can fall in the next bin, so the shares are
estimates, to compare between runs measured the same way (docs/performance.md).
"""

import collections
import sys

IDLE = (
    "sched",
    "yield",
    "syscall",
    "rayon",
    "crossbeam",
    "futex",
    "entry_SYSCALL",
    "switch",
    "raw_spin",
    "finish_task",
    "pick_next",
)


def main() -> None:
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    caller, width = (
        sys.argv[1],
        float(sys.argv[2]) / 1000 if len(sys.argv) > 2 else 0.001,
    )
    bins: dict[int, dict[str, str | None]] = collections.defaultdict(dict)
    for line in sys.stdin:
        parts = line.split(None, 3)
        if len(parts) < 3:
            continue
        tid, time = parts[0], float(parts[1].rstrip(":"))
        sym = parts[3].strip() if len(parts) > 3 else ""
        bins[int(time / width)][tid] = (
            sym if sym and not any(s in sym for s in IDLE) else None
        )
    if not bins:
        sys.exit("no samples on stdin (perf script -F tid,time,ip,sym)")
    first, last = min(bins), max(bins)
    alone: collections.Counter[str] = collections.Counter()
    counts = [0, 0, 0]
    for b in range(first, last + 1):
        working = {t: s for t, s in bins.get(b, {}).items() if s}
        counts[min(len(working), 2)] += 1
        if len(working) == 1:
            ((t, s),) = working.items()
            alone[("caller " if t == caller else "pool ") + s] += 1
    n = last - first + 1
    print(
        f"{n} bins: two or more working {counts[2] / n:.0%}, one {counts[1] / n:.0%}, none {counts[0] / n:.0%}"
    )
    for what, k in alone.most_common(20):
        print(f"{k / n:6.1%}  {what[:110]}")


if __name__ == "__main__":
    main()
